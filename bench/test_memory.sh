#!/bin/bash
# Peak resident memory of the default test suite, one pytest process per test file, one at a time.
# Usage (from the repository root): bench/test_memory.sh [OUT_DIR]   (default: /tmp/test_memory)
# Writes OUT_DIR/table.txt: "FILE EXIT_STATUS MAX_RSS_KB WALL_S" per file, heaviest packages first,
# and each file's pytest and /usr/bin/time -v output beside it. Run nothing else meanwhile.
out=${1:-/tmp/test_memory}
mkdir -p "$out"
: > "$out/table.txt"
py=${PYTHON:-python}
for f in tests/dreamer_plugin/test_*.py tests/cli/test_*.py tests/town_gym/test_*.py tests/test_*.py; do
  log="$out/$(echo "$f" | tr / _).log"
  start=$(date +%s)
  PYTHONPATH=$PWD OMP_NUM_THREADS=1 nice -n 10 /usr/bin/time -v "$py" -m pytest -q -p no:cacheprovider "$f" > "$log" 2>&1
  rc=$?
  rss=$(grep "Maximum resident" "$log" | awk '{print $NF}')
  echo "$f $rc $rss $(( $(date +%s) - start ))" >> "$out/table.txt"
done
