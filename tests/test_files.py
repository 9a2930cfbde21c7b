import pytest

from player.files import atomic_write, write_text_atomic


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "take.yaml"
    target.write_text("old\n")
    with pytest.raises(RuntimeError):
        with atomic_write(target) as f:
            f.write("half of the new")
            raise RuntimeError("crash mid-write")
    assert target.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["take.yaml"]


def test_a_completed_write_replaces_the_file(tmp_path):
    target = tmp_path / "log.csv"
    write_text_atomic(target, "new\n")
    write_text_atomic(target, "newer\n")
    assert target.read_text() == "newer\n"
    assert len(list(tmp_path.iterdir())) == 1
