"""Watches `fmc run --live` with the `websockets` package, a client that is not fmc's
code, as docs/recording.md ("Live view") says a Foxglove WebSocket client sees it.

Usage: live_view.py ws://HOST:PORT SECONDS

Connects (retrying until the server listens, at most SECONDS in all) with the subprotocol
foxglove.websocket.v1, checks serverInfo and advertise, subscribes to /fmc/wrench and
/fmc/run, and reads until the server closes: every binary frame is messageData (opcode
0x01) of one of its subscription ids with a JSON payload (the wrench keys on /fmc/wrench),
receive times do not go back, the run's end comes once and agrees with the wrench frames,
and the close is a normal one (1000). Prints one line; exits 1 with the reason on failure.
"""

import json
import struct
import sys
import time

from websockets.exceptions import ConnectionClosed, ConnectionClosedOK, InvalidHandshake
from websockets.sync.client import connect

SUBPROTOCOL = "foxglove.websocket.v1"
WRENCH_KEYS = {"t_s", "cycle", "frame", "fx_N", "fy_N", "fz_N", "tx_Nm", "ty_Nm", "tz_Nm"}
WRENCH_SUB, RUN_SUB = 5, 9


def fail(why):
    print(f"FAIL: {why}")
    sys.exit(1)


def open_connection(url, deadline):
    while True:
        try:
            return connect(
                url,
                subprotocols=[SUBPROTOCOL],
                open_timeout=5,
                close_timeout=5,
                max_size=1 << 24,
            )
        except (OSError, InvalidHandshake, TimeoutError) as e:
            if time.monotonic() > deadline:
                fail(f"cannot connect to {url}: {e}")
            time.sleep(0.2)


def remaining(deadline):
    left = deadline - time.monotonic()
    if left <= 0:
        fail("timed out before the run ended")
    return left


def main():
    url, seconds = sys.argv[1], float(sys.argv[2])
    deadline = time.monotonic() + seconds
    ws = open_connection(url, deadline)
    with ws:
        if ws.subprotocol != SUBPROTOCOL:
            fail(f"the server chose subprotocol {ws.subprotocol!r}")
        info = json.loads(ws.recv(timeout=remaining(deadline)))
        if info.get("op") != "serverInfo" or not isinstance(info.get("capabilities"), list):
            fail(f"first message is not serverInfo: {info}")
        adv = json.loads(ws.recv(timeout=remaining(deadline)))
        if adv.get("op") != "advertise":
            fail(f"second message is not advertise: {adv}")
        channels = {c["topic"]: c for c in adv["channels"]}
        for topic, c in channels.items():
            if c["encoding"] != "json" or c.get("schemaEncoding") != "jsonschema":
                fail(f"{topic}: encoding {c['encoding']}, schema {c.get('schemaEncoding')}")
            if json.loads(c["schema"]).get("type") != "object":
                fail(f"{topic}: the schema is not a JSON Schema object")
        for topic in ("/fmc/wrench", "/fmc/pose", "/fmc/control", "/fmc/run"):
            if topic not in channels:
                fail(f"{topic} not advertised: {sorted(channels)}")
        ws.send(
            json.dumps(
                {
                    "op": "subscribe",
                    "subscriptions": [
                        {"id": WRENCH_SUB, "channelId": channels["/fmc/wrench"]["id"]},
                        {"id": RUN_SUB, "channelId": channels["/fmc/run"]["id"]},
                    ],
                }
            )
        )
        wrench, ends, last_t = 0, [], 0
        while True:
            try:
                m = ws.recv(timeout=remaining(deadline))
            except ConnectionClosedOK:
                break
            except ConnectionClosed as e:
                fail(f"the connection closed abnormally: {e}")
            if isinstance(m, str):
                s = json.loads(m)
                if s.get("op") == "status" and s.get("level") == 2:
                    fail(f"the server reported an error: {s.get('message')}")
                continue
            if len(m) < 13:
                fail(f"a binary frame of {len(m)} bytes")
            op, sub, t = struct.unpack_from("<BIQ", m, 0)
            if op != 0x01:
                fail(f"opcode {op:#x}, expected messageData 0x01")
            payload = json.loads(m[13:])
            if t < last_t:
                fail(f"receive time went back: {t} after {last_t}")
            last_t = t
            if sub == WRENCH_SUB:
                if set(payload) != WRENCH_KEYS:
                    fail(f"/fmc/wrench keys {sorted(payload)}")
                if payload["cycle"] != wrench:
                    fail(f"/fmc/wrench cycle {payload['cycle']}, expected {wrench}")
                wrench += 1
            elif sub == RUN_SUB:
                ends.append(payload)
            else:
                fail(f"a frame for subscription {sub}, which was never made")
        code = ws.close_code
    if code != 1000:
        fail(f"close code {code}, expected 1000")
    if len(ends) != 1:
        fail(f"{len(ends)} end-of-run messages")
    end = ends[0]
    if wrench == 0:
        fail("no /fmc/wrench frame")
    if end["dropped"] == 0 and end["cycles"] != wrench:
        fail(f"{wrench} wrench frames, the run's end says {end['cycles']} cycles")
    print(
        f"ok: {wrench} /fmc/wrench frames, the run's end {json.dumps(end)}, closed {code}"
    )


if __name__ == "__main__":
    main()
