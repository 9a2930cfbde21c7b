"""Every shipped file in configs/ and every complete YAML example in README.md passes `player check`.

A README block that is deliberately not a whole file (a tour of the fields, one joint of a robot file) is marked
with an HTML comment on the line right before its fence, which GitHub does not render::

    <!-- fragment: why it is not a whole file -->
    ```yaml

Every other ``yaml`` block must be a complete animation, robot or rig file, and is checked as one.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml

from player.cli import main
from player.puppet.rig import load_rig
from player.robot import configs_dir, load_robot

README = Path(__file__).resolve().parents[1] / "README.md"
FRAGMENT = re.compile(r"^<!--\s*fragment\b.*-->\s*$")


def readme_yaml_blocks(text: str) -> list[tuple[int, str, bool]]:
    """``(line number, text, is_fragment)`` of every ```yaml block of a Markdown text."""
    lines = text.splitlines()
    blocks = []
    i = 0
    while i < len(lines):
        if lines[i].strip() == "```yaml":
            start = i
            end = next(j for j in range(i + 1, len(lines)) if lines[j].strip() == "```")
            fragment = start > 0 and bool(FRAGMENT.match(lines[start - 1].strip()))
            blocks.append((start + 1, "\n".join(lines[start + 1 : end]) + "\n", fragment))
            i = end
        i += 1
    return blocks


def kind_of(document: object) -> str:
    """Which file a YAML document is, from its top-level fields."""
    assert isinstance(document, dict), f"expected a mapping at the top level, found {type(document).__name__}"
    if "channels" in document:
        return "rig"
    if "joints" in document:
        return "robot"
    if "tracks" in document or "poses" in document:
        return "animation"
    raise AssertionError(f"neither an animation, a robot nor a rig file: fields {sorted(document)}")


def home_animation(robot_path: Path, folder: Path) -> Path:
    """An animation that holds every joint of a robot at home for a second (to check the robot file alone)."""
    document = yaml.safe_load(robot_path.read_text(encoding="utf-8"))
    file_units = document.get("units", "deg")
    tracks = {}
    for name, joint in document["joints"].items():
        home = joint.get("home", 0)
        track: dict[str, object] = {"keys": [[0, home], [1, home]]}
        if joint.get("type") == "slide":
            track["units"] = joint.get("units", "m")
        tracks[name] = track
    path = folder / f"home_of_{robot_path.stem}.yaml"
    path.write_text(yaml.safe_dump({"version": 1, "units": file_units, "tracks": tracks}), encoding="utf-8")
    return path


def check_file(path: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Assert that ``path`` passes the check of its kind."""
    kind = kind_of(yaml.safe_load(path.read_text(encoding="utf-8")))
    if kind == "animation":
        code = main(["check", str(path)])
    elif kind == "robot":
        code = main(["check", str(home_animation(path, tmp_path)), "--robot", str(path)])
    else:
        load_rig(path).check_joints(load_robot())
        return
    out, err = capsys.readouterr()
    assert code == 0, f"{path}: player check exited {code}\n{out}{err}"
    assert "clean" in out


SHIPPED = sorted(
    p for folder in ("animations", "robots", "rigs") for p in (configs_dir() / folder).glob("*.yaml")
)


def test_every_kind_ships():
    assert {p.parent.name for p in SHIPPED} == {"animations", "robots", "rigs"}


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_shipped_file_passes_check(path, tmp_path, capsys):
    check_file(path, tmp_path, capsys)


BLOCKS = readme_yaml_blocks(README.read_text(encoding="utf-8"))


def test_readme_blocks_are_found_and_fragments_are_marked():
    assert len(BLOCKS) >= 5
    assert 1 <= sum(fragment for _, _, fragment in BLOCKS) < len(BLOCKS)
    assert readme_yaml_blocks("<!-- fragment: x -->\n```yaml\na: 1\n```\n\n```yaml\nb: 2\n```\n") == [
        (2, "a: 1\n", True),
        (6, "b: 2\n", False),
    ]


@pytest.mark.parametrize(
    "line, text", [(line, text) for line, text, fragment in BLOCKS if not fragment], ids=lambda v: str(v)[:12]
)
def test_complete_readme_block_passes_check(line, text, tmp_path, capsys):
    path = tmp_path / f"readme_line_{line}.yaml"
    path.write_text(text, encoding="utf-8")
    check_file(path, tmp_path, capsys)


def test_a_failing_example_fails(tmp_path, capsys):
    """The oracle can say no: a track beyond the shipped arm's limits is not clean."""
    path = tmp_path / "too_far.yaml"
    path.write_text("version: 1\ntracks:\n  elbow:\n    keys: [[0, 75], [0.1, 175]]\n", encoding="utf-8")
    with pytest.raises(AssertionError, match="exited 1"):
        check_file(path, tmp_path, capsys)
