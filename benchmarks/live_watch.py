"""What a Foxglove viewer of the live view receives: per-topic message rates and bandwidth.

Usage (in a second terminal, before or while ``amrdock demo --live`` runs)::

    .venv/bin/python benchmarks/live_watch.py [ws://127.0.0.1:8765]

Connects with the Foxglove WebSocket subprotocol (``foxglove.sdk.v1``; retrying for up to
2 minutes until the server is up), subscribes to every topic the shipped layout shows plus
``/tf`` and ``/tf_static`` (what the Foxglove app subscribes to with that layout), and counts
messages and bytes until the server closes the connection. At the end it prints, per topic,
messages, Hz and kB/s over the wall time watched, the last server time announced (as sim time
after the 2026-01-01 epoch) and the layout topics that never arrived. Needs ``websockets``
(the dev extra).
"""

from __future__ import annotations

import argparse
import json
import struct
import time

from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from amrdock.live.layout import build_layout, layout_topics
from amrdock.runtime.recorder import DEFAULT_EPOCH_NS


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("url", nargs="?", default="ws://127.0.0.1:8765")
    ap.add_argument("--wait", type=float, default=120.0, help="s to wait for the server")
    a = ap.parse_args()
    want = layout_topics(build_layout()) | {"/tf", "/tf_static"}
    deadline = time.monotonic() + a.wait
    while True:
        try:
            ctx = connect(a.url, subprotocols=["foxglove.sdk.v1"], open_timeout=2.0)
            break
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.2)
    counts: dict[str, int] = {}
    nbytes: dict[str, int] = {}
    subs: dict[int, str] = {}
    server_ns = 0
    t0 = time.monotonic()
    with ctx as ws:
        try:
            while True:
                m = ws.recv(timeout=30.0)
                if isinstance(m, str):
                    doc = json.loads(m)
                    if doc["op"] == "advertise":
                        new = [c for c in doc["channels"] if c["topic"] in want]
                        subs.update({c["id"]: c["topic"] for c in new})
                        req = [{"id": c["id"], "channelId": c["id"]} for c in new]
                        ws.send(json.dumps({"op": "subscribe", "subscriptions": req}))
                elif m[0] == 0x01:  # message data: subscription id, log time, payload
                    topic = subs[struct.unpack_from("<I", m, 1)[0]]
                    counts[topic] = counts.get(topic, 0) + 1
                    nbytes[topic] = nbytes.get(topic, 0) + len(m)
                elif m[0] == 0x02:  # server time
                    server_ns = struct.unpack_from("<Q", m, 1)[0]
        except (ConnectionClosed, TimeoutError):
            pass
    wall = time.monotonic() - t0
    print(f"watched {wall:.1f} s wall; last server time {(server_ns - DEFAULT_EPOCH_NS) * 1e-9:.1f} s sim")
    for t in sorted(counts):
        print(f"  {t}: {counts[t]} msgs, {counts[t] / wall:.1f} Hz, {nbytes[t] / wall / 1e3:.0f} kB/s")
    print("layout topics never received:", sorted(want - set(counts)) or "none")


if __name__ == "__main__":
    main()
