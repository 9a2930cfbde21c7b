"""The pinned toolchain and the benchmarks' contract: what keeps CI's verdict from changing on its own."""

from __future__ import annotations

import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BENCHMARKS = ROOT / "tests" / "benchmarks"


def pins() -> dict[str, str]:
    lines = (ROOT / "constraints.txt").read_text(encoding="utf-8").splitlines()
    out = {}
    for line in lines:
        if not line.strip() or line.startswith("#"):
            continue
        name, sep, version = line.partition("==")
        assert sep and version.strip(), f"constraints.txt: {line!r} is not an exact pin (name==version)"
        key = re.sub(r"[-_.]+", "-", name.strip().lower())
        assert key not in out, f"constraints.txt pins {name} twice"
        out[key] = version.strip()
    return out


def requirement_name(requirement: str) -> str:
    return re.sub(r"[-_.]+", "-", re.split(r"[\s<>=!~;\[]", requirement, maxsplit=1)[0].lower())


def test_every_dependency_and_tool_is_pinned_exactly():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    pinned = pins()
    wanted = list(project["dependencies"])
    for extra in ("test", "bench"):
        wanted += project["optional-dependencies"][extra]
    missing = sorted({requirement_name(r) for r in wanted} - set(pinned))
    assert not missing, f"constraints.txt lacks {missing}: run `bash .ci/pin`"
    for tool in (
        "ruff",
        "mypy",
        "types-pyyaml",
        "import-linter",
        "pytest",
        "pytest-timeout",
        "hypothesis",
        "build",
    ):
        assert tool in pinned, tool


def test_the_tools_section_comes_first_for_ci_newest():
    text = (ROOT / "constraints.txt").read_text(encoding="utf-8")
    tools, marker, libraries = text.partition("# --- runtime")
    assert marker, "constraints.txt has no '# --- runtime' section marker (.ci/run --newest cuts there)"
    tool_names = {requirement_name(line) for line in tools.splitlines() if "==" in line}
    library_names = {requirement_name(line) for line in libraries.splitlines() if "==" in line}
    assert {"ruff", "mypy", "pytest"} <= tool_names
    assert {"numpy", "mujoco", "dynamixel-sdk", "pyyaml"} <= library_names
    assert not tool_names & library_names


def test_pyproject_keeps_lower_bounds_only():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    for requirement in project["dependencies"]:
        assert "==" not in requirement, f"a library does not pin its users: {requirement}"


def test_ci_and_the_readme_install_through_the_pin_file():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    test_command = next(line for line in readme.splitlines() if "python -m pytest" in line and "venv" in line)
    assert "-c constraints.txt" in test_command
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert "PIP_CONSTRAINT" in ci and "constraints.txt" in ci
    assert "run_all.py --quick" in ci


def benchmark_scripts() -> list[str]:
    return sorted(p.name for p in BENCHMARKS.glob("*.py") if p.name not in {"figures.py", "run_all.py"})


@pytest.mark.parametrize("script", benchmark_scripts())
def test_every_benchmark_takes_quick_and_json(script):
    completed = subprocess.run(
        [sys.executable, str(BENCHMARKS / script), "--help"], capture_output=True, text=True, timeout=120
    )
    assert completed.returncode == 0, completed.stderr
    assert "--quick" in completed.stdout and "--json" in completed.stdout


def test_run_all_finds_every_benchmark():
    sys.path.insert(0, str(BENCHMARKS))
    try:
        import run_all
    finally:
        sys.path.remove(str(BENCHMARKS))
    assert [f"{name}.py" for name in run_all.benchmarks()] == benchmark_scripts()


def test_a_figure_carries_the_schema(tmp_path):
    sys.path.insert(0, str(BENCHMARKS))
    try:
        import figures
    finally:
        sys.path.remove(str(BENCHMARKS))
    report = figures.Report("demo", quick=True)
    report.add(
        "per tick", 2.0, "us", reference=("scipy", 100.0), target=figures.Target(">=", 100, of="ratio")
    )
    report.add("speed", 3.0, "x real time", better="higher", target=figures.Target(">=", 4.0))
    out = tmp_path / "f.json"
    report.write(out)
    import json

    document = json.loads(out.read_text())
    first, second = document["figures"]
    assert set(first) == {
        "benchmark", "case", "unit", "ours", "reference", "better", "ratio", "target", "met", "load_avg"
    }  # fmt: skip
    assert first["ratio"] == pytest.approx(50.0) and first["met"] is False
    assert first["reference"] == {"name": "scipy", "value": 100.0}
    assert (
        second["ratio"] is None and second["met"] is False and second["target"]["text"] == ">= 4 x real time"
    )
    assert len(document["load_avg"]) == 3
