"""Run every benchmark script and print one JSON summary {name: result}."""
import json
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main():
    out = {}
    for script in ("bench_frf.py", "bench_lti.py", "bench_order.py", "bench_reduce.py",
                   "bench_rms.py", "bench_study.py", "bench_control.py", "bench_fullcar.py",
                   "bench_sweep.py", "bench_nonlinear.py"):
        proc = subprocess.run([sys.executable, str(HERE / script)], check=True,
                              capture_output=True, text=True)
        out[script[len("bench_"):-3]] = json.loads(proc.stdout)
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
