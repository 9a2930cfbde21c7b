"""An OSC sender process for the end-to-end test and the latency benchmark (not a test itself).

``python tests/puppet/osc_sender.py PORT SECONDS RATE_HZ [sine|distinct] [--on-go]`` sends ``/arm/elbow`` as
doubles at RATE_HZ on absolute deadlines, plus one unknown address and one control message, and prints one line
per message sent: ``unix_time_s,value`` (the time taken just before the send).

With ``--on-go`` it starts up, writes ``ready`` to stderr and sends only once a line comes on stdin: a test starts
it beside the player, so that the time a loaded machine takes to start a Python process is not taken out of the
player's run.
"""

from __future__ import annotations

import math
import sys
import time


def main(argv: list[str]) -> int:
    from pythonosc.osc_message_builder import OscMessageBuilder
    from pythonosc.udp_client import UDPClient

    on_go = "--on-go" in argv
    argv = [a for a in argv if a != "--on-go"]
    port, seconds, rate = int(argv[0]), float(argv[1]), float(argv[2])
    mode = argv[3] if len(argv) > 3 else "sine"
    client = UDPClient("127.0.0.1", port)
    if on_go:
        print("ready", file=sys.stderr, flush=True)
        sys.stdin.readline()

    def send(address: str, *values: object) -> None:
        builder = OscMessageBuilder(address)
        for v in values:
            builder.add_arg(v, "d" if isinstance(v, float) else None)
        client.send(builder.build())

    lines = []
    t0 = time.perf_counter()
    n = int(seconds * rate)
    for k in range(n):
        deadline = t0 + k / rate
        while (now := time.perf_counter()) < deadline:
            time.sleep(min(deadline - now, 0.0005))
        if mode == "sine":
            value = 0.5 + 0.4 * math.sin(2 * math.pi * 0.5 * k / rate)
        else:  # every value different, for matching each message to the tick that used it
            value = 0.05 + 0.9 * ((k * 0.6180339887498949) % 1.0)
        stamp = time.time()
        send("/arm/elbow", value)
        lines.append(f"{stamp:.6f},{value!r}")
        if k == n // 2:
            send("/arm/nobody", 1.0)
            send("/player/fade", 0.3)
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
