"""The study runner is a package of its own (issue 36): its command line answers under
``python -m hx.study``, each of its modules stays small, and the analysis package starts no process."""
from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PROCESS_MODULES = ("subprocess", "signal", "multiprocessing")


def test_no_module_of_the_study_package_passes_300_lines():
    sizes = {p.name: len(p.read_text().splitlines()) for p in (ROOT / "hx" / "study").glob("*.py")}
    assert {"cli.py", "runner.py", "study_file.py", "processes.py", "__main__.py"} <= set(sizes)
    assert all(n <= 300 for n in sizes.values()), sizes


def test_the_analysis_package_starts_no_process():
    """No module of hx.analysis imports subprocess, signal or multiprocessing: processes are the study's."""
    found = []
    for path in sorted((ROOT / "hx" / "analysis").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if isinstance(node, ast.ImportFrom) else []
            found += [f"{path.name}: {n}" for n in names if n.split(".")[0] in PROCESS_MODULES]
    assert not found, found


def test_python_m_hx_study_lists_the_jobs_sweeps_of_a_study_file(tmp_path):
    (tmp_path / "studies").mkdir()
    (tmp_path / "studies" / "s.yaml").write_text(
        "name: s\nexport: results/s\ncommon: [scale=smoke]\ngroups:\n"
        "  - name: g\n    grid: {env: [chain], method: [ours, max], seed: [0, 1]}\n")
    done = subprocess.run([sys.executable, "-m", "hx.study", "commands", str(tmp_path / "studies" / "s.yaml"),
                           "--scale", "paper", "--launcher", "slurm"], capture_output=True, text=True, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == ("hx-run -m hydra/launcher=slurm env=chain method=ours,max seed=0,1 scale=paper "
                                   "++experiment.sweep=s_g")
    wrong = subprocess.run([sys.executable, "-m", "hx.study", "nope", str(tmp_path / "studies" / "s.yaml")],
                           capture_output=True, text=True, cwd=ROOT)
    assert wrong.returncode == 2 and "invalid choice: 'nope'" in wrong.stderr


def test_hx_has_one_class_named_job_and_one_package_named_study():
    """One word, one meaning: ``Job`` is the job as Hydra launched it (hx.run.job); a study is hx.study's,
    and the Optuna side (hx.tune, hx.sweeper) names no module after it."""
    jobs = [f"{p.relative_to(ROOT)}" for p in (ROOT / "hx").rglob("*.py")
            for node in ast.walk(ast.parse(p.read_text())) if isinstance(node, ast.ClassDef) and node.name == "Job"]
    assert jobs == ["hx/run/job.py"]
    named = [str(p.relative_to(ROOT)) for top in ("hx", "hydra_plugins") for p in (ROOT / top).rglob("*stud*")]
    assert [n for n in named if not n.startswith("hx/study/")] == ["hx/study"]
