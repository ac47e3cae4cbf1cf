"""The Python scripts under scripts/ that are built on the module: known answers, bad input."""
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DIAGNOSE = os.path.join(ROOT, "scripts", "diagnose-problem")
GLOBAL_2D = os.path.join(ROOT, "data", "corpus", "tune", "gfc2d_granularflowonwall_00069_00350_mu0.5_noise1e-3_s1.hdf5")
LOCAL_3D = os.path.join(ROOT, "data", "fclib", "Capsules-i125-1213.hdf5")


def run(*args):
    return subprocess.run([sys.executable, DIAGNOSE, *args], capture_output=True, text=True, timeout=300)


def table_rows(text):
    """The rows of the trajectory table: (iterations, error, polish error)."""
    rows = []
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 7 and cells[0].isdigit():
            rows.append((int(cells[0]), float(cells[1]), float(cells[6])))
    return rows


def test_diagnose_problem_on_a_solved_problem_polishes_to_round_off():
    # nsgs solves this 69-contact global problem in a few dozen sweeps; from its
    # converged iterate the contact states are right, so the status-constrained solve
    # is the solution itself (round-off), and from the first sweep it is not.
    done = run(GLOBAL_2D, "--checkpoints", "1,2000")
    assert done.returncode == 0, done.stderr
    rows = table_rows(done.stdout)
    assert [r[0] for r in rows] == [1, 2000]
    assert rows[-1][1] < 1e-10
    assert rows[-1][2] < 1e-10
    assert rows[0][1] > 1e-6
    assert "self-stress modes" in done.stdout


def test_diagnose_problem_refuses_bad_input_in_one_line():
    for args, words in [((LOCAL_3D,), "a 2D global problem is needed"),
                        ((os.path.join(ROOT, "no-such.hdf5"),), "no such file"),
                        ((GLOBAL_2D, "--checkpoints", "10,5"), "increasing integers"),
                        ((GLOBAL_2D, "--transform", "merge-pairs:2"), "C in [0, 1)")]:
        done = run(*args)
        assert done.returncode != 0
        assert done.stdout == ""
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1 and words in lines[0], done.stderr


STUDY = os.path.join(ROOT, "scripts", "quasi-static-study")


def run_study(*args):
    cli = os.environ.get("NSCD_CLI") or os.path.join(ROOT, "build", "nscd")
    return subprocess.run([sys.executable, STUDY, "--nscd", cli, *args], capture_output=True, text=True, timeout=600)


def test_quasi_static_study_runs_each_variant_once_and_tabulates_them(tmp_path):
    out = str(tmp_path / "study")
    args = ("--variants", "preset,velocity-0.05", "--particles", "40", "--eps-q", "0.02", "--etas", "0.2",
            "--out", out)
    first = run_study(*args)
    assert first.returncode == 0, first.stderr
    rows = [line for line in first.stdout.splitlines() if line.startswith("| preset") or line.startswith("| velocity")]
    assert len(rows) == 2
    assert "overlap_removal=velocity" in rows[1]
    for variant, removal in (("preset", "projection"), ("velocity-0.05", "velocity")):
        with open(os.path.join(out, variant, "eta0.2_s1", "parameters.toml")) as f:
            lines = [line.replace('"', "") for line in f.read().splitlines()]
        assert f"overlap_removal = {removal}" in lines
    assert os.path.exists(os.path.join(out, "study.md")) and os.path.exists(os.path.join(out, "study.csv"))
    again = run_study(*args)  # every run exists: nothing is run again, the same table
    assert again.returncode == 0
    assert "done before" in again.stderr and again.stdout == first.stdout


def test_quasi_static_study_refuses_an_unknown_variant_in_one_line(tmp_path):
    out = str(tmp_path / "study")
    done = run_study("--variants", "preset,nope", "--out", out)
    assert done.returncode != 0
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "unknown variant 'nope'" in lines[0]
    assert not os.path.exists(out)


CERTIFY = os.path.join(ROOT, "scripts", "certify-existence")


def disk_between_walls(path, w_normal):
    """One disk (x, y, theta; unit mass and inertia) between two fixed walls, normals +x
    (left contact) and -x (right); w_normal: the two contacts' w_N."""
    import numpy as np
    import scipy.sparse as sp
    sys.path.insert(0, os.path.join(ROOT, "build", "python"))
    import nscd
    radius = 0.5
    # Columns: left (N, T), right (N, T); u = H^T v + w.
    H = np.array([[1.0, 0.0, -1.0, 0.0],
                  [0.0, 1.0, 0.0, -1.0],
                  [0.0, -radius, 0.0, -radius]])
    w = np.array([w_normal[0], 0.0, w_normal[1], 0.0])
    problem = nscd.GlobalProblem(M=sp.identity(3, format="csc"), H=sp.csc_matrix(H),
                                 f=np.array([0.0, -1.0, 0.0]), w=w, mu=np.array([0.5, 0.5]))
    nscd.write_fclib(str(path), problem)


def run_certify(*args):
    return subprocess.run([sys.executable, CERTIFY, *args], capture_output=True, text=True, timeout=300)


def test_certify_existence_proves_existence_and_non_existence(tmp_path):
    # Both contacts asked to open (w_N = -1 at each, an overlap pushed out at both sides):
    # no velocity of the disk opens both, so no solution; the certificate is the pair of
    # equal normal impulses. With the right contact closing at w_N = +1, v_x = 1 opens
    # the left one and keeps the right one open: a solution exists.
    squeezed, free = tmp_path / "squeezed.hdf5", tmp_path / "free.hdf5"
    disk_between_walls(squeezed, (-1.0, -1.0))
    disk_between_walls(free, (-1.0, 1.0))
    done = run_certify(str(squeezed), str(free), "--csv", str(tmp_path / "t.csv"))
    assert done.returncode == 0, done.stderr
    lines = {line.split()[0]: line for line in done.stdout.splitlines()[1:]}
    assert "no solution (frictionless certificate on 2 contacts)" in lines["squeezed"]
    assert float(lines["squeezed"].split()[3]) < 0
    assert "a solution exists" in lines["free"]
    assert (tmp_path / "t.csv").read_text().count("\n") == 3


def test_certify_existence_on_the_engine_problems_of_the_corpus():
    # The corpus' start-of-shear steps (tune half), which every backend stalls on at tight
    # tolerances, have a solution (docs/results/hard-problems.md).
    step = os.path.join(ROOT, "data", "corpus", "tune", "eta0.4_n500_s1_shear_step_1.hdf5")
    done = run_certify(step)
    assert done.returncode == 0, done.stderr
    assert "a solution exists" in done.stdout


def test_certify_existence_refuses_bad_input_in_one_line():
    done = run_certify(os.path.join(ROOT, "no-such.hdf5"))
    assert done.returncode != 0 and done.stdout == ""
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "no such file" in lines[0]


PICTURE = os.path.join(ROOT, "scripts", "paraview-picture")


def tiny_biaxial_run(nscd, out, eta, particles, eps_q_max):
    """A quick-preset biaxial run of a few particles into out (asserts that it ends well)."""
    made = subprocess.run([nscd, "biaxial", "--preset", "quick", "--eta", str(eta), "--quiet", "--no-plots",
                           "--set", f"particles={particles},eps_q_max={eps_q_max}", "--out", str(out)],
                          capture_output=True, text=True, timeout=300)
    assert made.returncode == 0, made.stderr


def test_paraview_picture_refuses_bad_input_in_one_line(tmp_path):
    # The arguments are checked before ParaView is imported: this runs without it.
    for args, words in ((["no-such.xdmf", str(tmp_path / "x.png")], "no such file"),
                        ([PICTURE, str(tmp_path / "x.jpg")], "must be a .png"),
                        ([PICTURE, str(tmp_path / "x.png"), "--zoom", "-1"], "--zoom: bad value")):
        done = subprocess.run([sys.executable, PICTURE, *args], capture_output=True, text=True, timeout=60)
        assert done.returncode == 2 and done.stdout == ""
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1 and words in lines[0], done.stderr
    assert not (tmp_path / "x.png").exists()


def test_paraview_picture_draws_a_packing(tmp_path):
    """Needs ParaView's pvbatch and Xvfb (not in scripts/setup): skipped without them."""
    import shutil
    import time
    import pytest
    pvbatch, xvfb = shutil.which("pvbatch"), shutil.which("Xvfb")
    nscd = os.path.join(ROOT, "build", "nscd")
    if not (pvbatch and xvfb and os.path.exists(nscd)):
        pytest.skip("pvbatch, Xvfb or build/nscd missing")
    run_dir = tmp_path / "run"
    tiny_biaxial_run(nscd, run_dir, eta=0.5, particles=100, eps_q_max=0.01)
    display = ":%d" % (50 + os.getpid() % 1000)
    server = subprocess.Popen([xvfb, display, "-noreset", "-screen", "0", "1024x1024x24", "-nolisten", "tcp"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        time.sleep(2)
        out = tmp_path / "packing.png"
        done = subprocess.run([pvbatch, PICTURE, str(run_dir / "snapshots" / "eps_q_0.0100.xdmf"), str(out),
                               "--size", "300"], capture_output=True, text=True, timeout=300,
                              env=dict(os.environ, DISPLAY=display))
        assert done.returncode == 0, done.stderr[-2000:]
        assert "wrote" in done.stdout and out.stat().st_size > 1000
        with open(out, "rb") as f:
            assert f.read(8) == b"\x89PNG\r\n\x1a\n"
    finally:
        server.terminate()
        server.wait()


def test_sweep_report_says_how_far_each_run_got_and_what_it_cost(tmp_path):
    """A finished run and one not started: the report's table of runs names both."""
    import shutil
    import pytest
    nscd = os.path.join(ROOT, "build", "nscd")
    if not os.path.exists(nscd):
        pytest.skip("build/nscd missing")
    finished = tmp_path / "eta_0.20_seed_1"
    tiny_biaxial_run(nscd, finished, eta=0.2, particles=40, eps_q_max=0.02)
    waiting = tmp_path / "eta_0.40_seed_1"
    waiting.mkdir()
    shutil.copy(finished / "parameters.toml", waiting / "parameters.toml")
    done = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "sweep_report.py"), str(tmp_path)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "runs.md" in (tmp_path / "comparison.md").read_text()
    text = (tmp_path / "runs.md").read_text()
    rows = {cells[0]: cells for cells in ([c.strip() for c in line.strip().strip("|").split("|")]
                                          for line in text.splitlines() if line.startswith("| eta_"))}
    assert rows["eta_0.20_seed_1"][1] == "finished"
    steps, shear = rows["eta_0.20_seed_1"][3].replace("(", "").replace(")", "").split()
    assert int(steps) > int(shear) > 0
    assert float(rows["eta_0.20_seed_1"][5]) > 0  # s per particle-step
    assert rows["eta_0.40_seed_1"][1] == "started, no checkpoint yet"


def test_written_files_are_readable_as_files_opened_there(tmp_path):
    sys.path.insert(0, os.path.join(ROOT, "scripts"))
    import nscd_plots
    old = os.umask(0o022)
    try:
        path = nscd_plots.write_text(str(tmp_path / "report.md"), "text\n")
    finally:
        os.umask(old)
    assert open(path).read() == "text\n"
    assert os.stat(path).st_mode & 0o777 == 0o644
    assert [p.name for p in tmp_path.iterdir()] == ["report.md"]


def test_sweep_report_lists_the_verdicts_that_changed_against_an_earlier_report(tmp_path):
    """--previous: a verdict that flipped is listed with both statistics; the others counted."""
    sys.path.insert(0, os.path.join(ROOT, "scripts"))
    import sweep_report
    (tmp_path / "comparison.md").write_text(
        "# Elongation sweep\n\n## Comparison\n\n"
        "| quantity | η = 0.00 | paper's trend | ours | matches |\n|---|---|---|---|---|\n"
        "| z residual | 3.1 | monotone up | ρ = +0.43 | **no** |\n"
        "| a_c | 0.3 | monotone up | ρ = +1.00 | **yes** |\n"
        "| q/p (snapshots) | 0.31 |  |  |  |\n"
        "| k_cc \\| k_cs | 1.0 | crossing | η = 0.68 | **no** |\n\n"
        "## Quasi-static check\n\n| run | passed |\n|---|---|\n| eta_0.00_seed_1 | **no** |\n")
    before = sweep_report.read_verdicts(str(tmp_path / "comparison.md"))
    assert before == {"z residual": ("ρ = +0.43", "no"), "a_c": ("ρ = +1.00", "yes"),
                      "k_cc | k_cs": ("η = 0.68", "no")}
    now = {"z residual": ("ρ = +0.93", "yes"), "a_c": ("ρ = +0.99", "yes"), "P(c) peak": ("ρ = 0", "no")}
    text = "\n".join(sweep_report.changed_verdicts_md(now, before, "old"))
    assert "| z residual | ρ = +0.43 | no | ρ = +0.93 | **yes** |" in text
    assert "a_c |" not in text.split("1 verdict(s) changed")[0].split("|---|")[-1]
    assert "Judged here only: P(c) peak." in text
    assert "Judged in the earlier report only: k_cc | k_cs." in text
    assert "1 verdict(s) changed, 1 unchanged." in text


def test_isostaticity_finds_a_frictionless_disk_packing_isostatic(tmp_path):
    """The compaction is frictionless: its disks' backbone carries one point contact per DOF
    (Roux 2000), and the counts add up."""
    import pytest
    nscd = os.path.join(ROOT, "build", "nscd")
    if not os.path.exists(nscd):
        pytest.skip("build/nscd missing")
    run = tmp_path / "disks"
    tiny_biaxial_run(nscd, run, eta=0.0, particles=60, eps_q_max=0.0)
    done = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "isostaticity"),
                           str(run / "snapshots" / "compacted.h5")], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    fields = dict(part.strip().rsplit(" ", 1) for part in done.stdout.split(":", 1)[1].split(","))
    backbone = int(fields["backbone"])
    assert 0.8 * 60 <= backbone <= 60
    assert abs(float(fields["N_c/N_f"]) - 1.0) <= 0.05
    assert int(fields["DOFs"]) >= 2 * backbone          # 2 per disk, and the pushed walls' free DOFs
    assert float(fields["z_pairs"]) == float(fields["z_points"])  # disks: no side-side contacts


def test_isostaticity_refuses_bad_input_in_one_line(tmp_path):
    script = os.path.join(ROOT, "scripts", "isostaticity")
    not_hdf5 = tmp_path / "x.h5"
    not_hdf5.write_text("text")
    for args, words in (([str(tmp_path / "missing.h5")], "no such file"), ([str(not_hdf5)], "x.h5"),
                        ([str(not_hdf5), "--min-contacts", "0"], "--min-contacts")):
        done = subprocess.run([sys.executable, script, *args], capture_output=True, text=True, timeout=60)
        assert done.returncode == 2 and done.stdout == ""
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1 and words in lines[0], done.stderr
