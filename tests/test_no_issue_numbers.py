"""No code or comment cites a tracker issue by number: a reader has no tracker, so say what is meant."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
FOLDERS = ("town_gym", "dreamer_plugin", "cli", "tests", "examples", "bench")
# "issue 9", "issue-9", "issues 10 and 11", "issue #9"
CITATION = re.compile(r"\bissues?[ -]#?[0-9]", re.IGNORECASE)


def test_no_source_file_cites_an_issue_number():
    hits = []
    for folder in FOLDERS:
        for path in sorted((ROOT / folder).rglob("*")):
            if path.suffix not in (".py", ".yaml", ".yml", ".toml") or path == Path(__file__).resolve():
                continue
            for n, line in enumerate(path.read_text().splitlines(), 1):
                if CITATION.search(line):
                    hits.append(f"{path.relative_to(ROOT)}:{n}: {line.strip()}")
    assert not hits, "say what the issue meant instead of its number:\n" + "\n".join(hits)
