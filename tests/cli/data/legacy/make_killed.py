"""Write a run killed after its first checkpoint, with main's code (legacy .resume.pkl, torch pickle)."""
import sys
from pathlib import Path

from cli import protocol

algo, out, preset, *sets = sys.argv[1:]
cfg = protocol.make_run_config(algo, 2, preset, sets=sets)
rd = protocol.prepare_run_dir(Path(out), cfg)
class Killed(BaseException):
    pass
real = protocol.ValidationCallback.validate
def validate_then_die(self, step):
    real(self, step)
    raise Killed
protocol.ValidationCallback.validate = validate_then_die
try:
    protocol.train(rd, progress_bar=False)
except Killed:
    pass
print(rd.checkpoint_steps(), rd.status())
