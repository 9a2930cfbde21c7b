from __future__ import annotations

from player.backends.base import Backend, Capabilities
from player.cli import main


def test_compliant_teach_on_the_sim_is_refused_before_a_word_and_names_no_class(tmp_path, capsys):
    out_path = tmp_path / "take.yaml"
    code = main(
        [
            "teach",
            "--backend",
            "sim",
            "--compliant",
            "--continuous",
            "--duration",
            "0.3",
            "--out",
            str(out_path),
        ]
    )
    out, err = capsys.readouterr()
    assert code == 2
    assert out == ""  # nothing announced: no "compliant on ... move the arm by hand"
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "the simulated arm has no compliant mode" in lines[0]
    assert "SimBackend" not in err and "Backend" not in err
    assert not out_path.exists()


def test_every_backend_states_what_it_can_do():
    from player.backends.dynamixel.backend import DynamixelBackend
    from sim.backend import SimBackend

    assert Backend.capabilities == Capabilities()  # a bare backend promises only to measure
    assert SimBackend.capabilities.can_go_limp and not SimBackend.capabilities.compliant
    assert DynamixelBackend.capabilities == Capabilities(True, True, True, True)
    for cls in (SimBackend, DynamixelBackend):
        assert cls.description.startswith("the ") and "Backend" not in cls.description


def test_the_puppet_status_line_shows_a_slide_channel_in_mm(capsys):
    from types import SimpleNamespace

    from player.cli.puppet import LiveStatus

    hinge = SimpleNamespace(name="pan", readable=("deg", 3.141592653589793 / 180))
    lift = SimpleNamespace(name="lift", readable=("mm", 1e-3))
    channel = SimpleNamespace(input=0.017, state="live", spec=SimpleNamespace(joint="lift"))
    pan = SimpleNamespace(input=0.5, state="live", spec=SimpleNamespace(joint="pan"))
    loop = SimpleNamespace(
        phase="live",
        t=1.0,
        gate=None,
        robot=SimpleNamespace(joints=[hinge, lift]),
        layers=SimpleNamespace(outputs=[0.5, 0.0175], sources=["live", "live"]),
        channels={0: pan, 1: channel},
    )
    status = LiveStatus(False)
    status.enabled = True
    status(loop)
    line = capsys.readouterr().err
    assert "lift   17.0>  17.5 mm live" in line
    assert "pan   28.6>  28.6 deg live" in line
