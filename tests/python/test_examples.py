"""The Python examples (examples/python/) run, and the work-precision example gives the C++
bench's verdicts: the same backends, and per backend and tolerance the same status and
iteration count as `nscd bench` on the same file (the solves are deterministic)."""
import csv
import os
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
EXAMPLES = os.path.join(ROOT, "examples", "python")
CLI = os.environ.get("NSCD_CLI", "")
PROBLEM = os.path.join(ROOT, "data", "fclib", "Capsules-i125-1213.hdf5")  # local 3D, 286 contacts


def run_example(name, *args):
    return subprocess.run([sys.executable, os.path.join(EXAMPLES, name), *args], capture_output=True, text=True,
                          timeout=600, env=dict(os.environ))


def test_work_precision_example_gives_the_bench_verdicts(tmp_path):
    if not CLI:
        pytest.skip("NSCD_CLI (the nscd command) not set")
    done = run_example("work_precision.py", PROBLEM, "--tol", "1e-4,1e-8", "--repeat", "1",
                       "--out", str(tmp_path / "wp.png"))
    assert done.returncode == 0, done.stderr
    example = {}
    for line in done.stdout.splitlines():
        cells = line.split()
        if len(cells) == 6 and cells[1].replace("e-", "").replace(".", "").isdigit():
            example[(cells[0], float(cells[1]))] = (cells[2], int(cells[3]))
    assert example, done.stdout
    assert (tmp_path / "wp.png").stat().st_size > 1000

    bench = subprocess.run([CLI, "bench", PROBLEM, "--tol", "1e-4,1e-8", "--repeat", "1", "--out", str(tmp_path / "b")],
                           capture_output=True, text=True, timeout=600)
    assert bench.returncode == 0, bench.stderr
    with open(tmp_path / "b" / "results.csv") as f:
        rows = [r for r in csv.DictReader(f) if r["status"] != "unsupported"]
    verdicts = {(r["solver"], float(r["tolerance"])): (r["status"].replace(" ", "_"), int(r["iterations"])) for r in rows}
    assert set(example) == set(verdicts), (sorted(example), sorted(verdicts))
    for key, (status, iterations) in verdicts.items():
        assert example[key][0].replace(" ", "_") == status, key
        assert example[key][1] == iterations, key


def test_drop_in_box_example_settles_the_disks_on_the_walls():
    done = run_example("drop_in_box.py")
    assert done.returncode == 0, done.stderr
    last = done.stdout.strip().splitlines()[-1]
    # "walls carry W N, the disks weigh G N": at rest the walls carry the weight
    words = last.split()
    carried, weight = float(words[2]), float(words[-2])
    assert carried == pytest.approx(weight, rel=1e-3), last
