"""float_message against python-osc's builder (an independent encoder), for every padding of the address."""

import pytest

pytest.importorskip("pythonosc")

from pythonosc.osc_message import OscMessage  # noqa: E402
from pythonosc.osc_message_builder import OscMessageBuilder  # noqa: E402

from player.errors import OptionError  # noqa: E402
from player.puppet.osc_message import float_message  # noqa: E402


@pytest.mark.parametrize("address", ["/a", "/ab", "/abc", "/abcd", "/arm/base", "/arm/elbow", "/x/y/z/w1"])
@pytest.mark.parametrize("value", [0.0, -1.0, 0.25, 1e-30, -123456.789])
def test_the_bytes_are_what_python_osc_builds(address, value):
    builder = OscMessageBuilder(address)
    builder.add_arg(value, "f")
    assert float_message(address, value) == builder.build().dgram
    parsed = OscMessage(float_message(address, value))
    assert parsed.address == address and parsed.params == [pytest.approx(value, rel=1e-7)]


@pytest.mark.parametrize(
    "address", ["", "/", "arm/base", "/arm base", "/arm/*", "/arm/{a,b}", "/bras/é", "/a\n"]
)
def test_an_address_that_is_not_plain_is_refused(address):
    with pytest.raises(OptionError, match="expected an OSC address such as /arm/base") as info:
        float_message(address, 0.0)
    assert info.value.field == "address"


@pytest.mark.parametrize("value", [float("nan"), float("inf")])
def test_a_value_that_is_not_finite_is_refused(value):
    with pytest.raises(OptionError, match="expected a finite value") as info:
        float_message("/a", value)
    assert info.value.field == "value"
