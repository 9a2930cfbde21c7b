"""Hostile and odd animation files: every one is a one-line error, quickly, with a short message."""

from __future__ import annotations

import time

import pytest

from player.animation import load_animation
from player.errors import AnimationError


def _bomb(levels: int) -> str:
    """A "billion laughs" document: each level a list of ten aliases of the one before."""
    lines = ["version: 1", "x0: &a0 [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]"]
    for i in range(1, levels + 1):
        lines.append(f"x{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]")
    lines.append(f"tracks: {{base: {{keys: [[0, 0], [1, *a{levels}]]}}}}")
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("levels", [5, 9])
def test_an_alias_bomb_is_refused_quickly(tmp_path, levels):
    path = tmp_path / "bomb.yaml"
    path.write_text(_bomb(levels))
    start = time.process_time()  # CPU time of this process: what the file cost us, whatever else runs
    with pytest.raises(AnimationError, match="aliases expand") as info:
        load_animation(path)
    assert time.process_time() - start < 5.0
    assert len(str(info.value)) < 300 and "\n" not in str(info.value)


def test_a_recursive_alias_is_refused(tmp_path):
    path = tmp_path / "loop.yaml"
    path.write_text("version: 1\ntracks: &t {base: {keys: [[0, 0], [1, 1]]}, again: *t}\n")
    with pytest.raises(AnimationError, match="recursive|aliases expand|expected"):
        load_animation(path)


def test_a_few_honest_aliases_still_load(tmp_path):
    path = tmp_path / "reuse.yaml"
    path.write_text(
        "version: 1\ntracks:\n  base: &same {keys: [[0, 0], [1, 10]]}\n  shoulder: *same\n  elbow: *same\n"
    )
    assert set(load_animation(path).tracks) == {"base", "shoulder", "elbow"}


@pytest.mark.parametrize(
    ("value", "fragment"),
    [
        ("9" * 5000, "number"),  # more digits than Python turns into an int
        ("1" + "0" * 400, "below 1.8e308"),  # an int too large for a float
    ],
)
def test_numeric_oddities_are_one_line_errors(tmp_path, value, fragment):
    path = tmp_path / "odd.yaml"
    path.write_text(f"version: 1\ntracks: {{base: {{keys: [[0, 0], [1, {value}]]}}}}\n")
    with pytest.raises(AnimationError, match=fragment) as info:
        load_animation(path)
    assert len(str(info.value)) < 300 and "\n" not in str(info.value)


def test_a_huge_string_in_a_field_is_quoted_as_an_excerpt(tmp_path):
    path = tmp_path / "long.yaml"
    path.write_text("version: 1\nunits: " + "x" * 100_000 + "\ntracks: {base: {keys: [[0, 0], [1, 1]]}}\n")
    with pytest.raises(AnimationError) as info:
        load_animation(path)
    assert len(str(info.value)) < 600 and "100,002 characters" in str(info.value)  # its repr, quotes included


def test_too_many_tracks_are_refused_before_any_curve_is_built(tmp_path):
    path = tmp_path / "many.yaml"
    path.write_text("version: 1\ntracks:\n" + "".join(f"  j{i}: {{keys: [[0, 0]]}}\n" for i in range(5000)))
    start = time.process_time()
    with pytest.raises(AnimationError, match="5,000 tracks; expected at most"):
        load_animation(path)
    assert time.process_time() - start < 10.0


def test_a_long_take_loads_in_time_linear_in_its_size(tmp_path):
    def write(n: int):
        path = tmp_path / f"take{n}.yaml"
        keys = "".join(f"    - [{k * 0.01:.2f}, {k % 90}]\n" for k in range(n))
        path.write_text(f"version: 1\ntracks:\n  base:\n    keys:\n{keys}")
        return path

    small, large = write(2_000), write(20_000)
    costs = []
    for path in (small, large):
        # The least CPU time of three loads: another process sharing the cores (its cache, the clock it leaves)
        # only ever adds to one.
        runs = []
        for _ in range(3):
            start = time.process_time()
            assert len(load_animation(path).tracks["base"].curve.keys) in (2_000, 20_000)
            runs.append(time.process_time() - start)
        costs.append(min(runs))
    assert costs[1] < 20 * costs[0] + 0.5  # 10x the keys: about 10x the CPU, not 100x
