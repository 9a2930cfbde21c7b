"""The CI profile of tests/conftest.py: a printed seed that reproduces what was drawn."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

pytest_plugins = ["pytester"]

CONFTEST = Path(__file__).with_name("conftest.py")

DRAWS = """
from hypothesis import Phase, given, settings, strategies as st

@settings(phases=[Phase.generate], max_examples=5)
@given(st.integers(0, 2**62))
def test_draw(x):
    with open("draws.txt", "a") as f:
        f.write(f"{x}\\n")
"""


def run(pytester: pytest.Pytester, monkeypatch: pytest.MonkeyPatch, **env: str) -> tuple[str, list[str]]:
    """One run of the drawing test under ``env``: (the header's seed, the values drawn)."""
    for name in ("CI", "HYPOTHESIS_SEED"):
        monkeypatch.delenv(name, raising=False)
    for name, value in env.items():
        monkeypatch.setenv(name, value)
    draws = pytester.path / "draws.txt"
    draws.unlink(missing_ok=True)
    result = pytester.runpytest_subprocess("-p", "no:cacheprovider")
    result.assert_outcomes(passed=1)
    match = re.search(r"hypothesis seed (\d+)", result.stdout.str())
    return (match.group(1) if match else ""), draws.read_text().split()


def test_ci_prints_a_seed_and_the_seed_reproduces_the_draws(pytester, monkeypatch):
    pytester.makeconftest(CONFTEST.read_text(encoding="utf-8"))
    pytester.makepyfile(test_draws=DRAWS)
    seed, drawn = run(pytester, monkeypatch, CI="1")
    assert seed, "the header names no seed"
    assert run(pytester, monkeypatch, CI="1", HYPOTHESIS_SEED=seed) == (seed, drawn)
    other_seed, other = run(pytester, monkeypatch, CI="1")
    assert other_seed != seed and other != drawn  # not derandomized: another run draws other values


PROFILE = """
from hypothesis import settings

def test_profile():
    assert settings().deadline is None and settings().database is None
"""


def test_ci_has_no_per_example_deadline_and_ci_run_selects_it(pytester, monkeypatch):
    pytester.makeconftest(CONFTEST.read_text(encoding="utf-8"))
    pytester.makepyfile(test_profile=PROFILE)
    for name in ("CI", "HYPOTHESIS_SEED"):
        monkeypatch.delenv(name, raising=False)
    pytester.runpytest_subprocess("-p", "no:cacheprovider").assert_outcomes(failed=1)  # Hypothesis' default
    monkeypatch.setenv("CI", "true")
    pytester.runpytest_subprocess("-p", "no:cacheprovider").assert_outcomes(passed=1)
    ci_run = (CONFTEST.parent.parent / ".ci" / "run").read_text(encoding="utf-8")
    assert re.search(r"^export CI=true$", ci_run, re.MULTILINE), ".ci/run does not set CI for pytest"
