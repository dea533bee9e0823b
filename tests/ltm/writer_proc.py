"""A writer process of the LTM crash test (tests/ltm/test_crash.py).

Writes ``--count`` transactions of three ops each (a goal W<name>_<i>, an edge task -> it,
a context of it) as fast as the LTM acknowledges them, retrying through an LTM restart with
the same request id. Appends ``ack <i> <request_id> <seq,seq,seq>`` for every acknowledged
write to ``--out`` (flushed), then ``writes_done``; follows the change feed from seq 0 the
whole time, waits for ``--release`` to exist, catches up to the LTM's newest seq and appends
``seen <seqs...>`` and ``done``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from motive.bus import Bus, BusConfig  # noqa: E402
from motive.ltm_client import LtmClient, new_request_id  # noqa: E402
from motive.messages.ltm import Edge, Goal, LtmChange, PutEdge, PutGoal, RecordContext  # noqa: E402


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--connect", required=True)
    p.add_argument("--ns", required=True)
    p.add_argument("--robot", required=True)
    p.add_argument("--name", required=True)
    p.add_argument("--count", type=int, default=60)
    p.add_argument("--out", required=True)
    p.add_argument("--release", required=True)
    a = p.parse_args()
    cfg = BusConfig(connect=[a.connect], ns=a.ns, robot=a.robot)
    out = open(a.out, "a", buffering=1)  # noqa: SIM115 - line-buffered log of acks
    seen: list[int] = []
    with Bus(cfg, a.name) as bus:
        ltm = LtmClient(bus, writer=a.name, timeout=3.0, retries=80, retry_wait=0.25)
        follower = ltm.follow_changes(lambda ch: seen.append(ch.seq), since=0, poll_s=0.5)
        for i in range(a.count):
            gid = f"W{a.name}_{i}"
            rid = new_request_id(a.name)
            reply = ltm.write(
                [
                    PutGoal(goal=Goal(id=gid, name=gid, predicate=f"holding > {i}", origin="discovered")),
                    PutEdge(edge=Edge(src="task", dst=gid, src_kind="drive", origin="learned", evidence=i)),
                    RecordContext(goal=gid, policy="explore", success=True, conditions={"i": i}, tick=i),
                ],
                request_id=rid,
            )
            out.write(f"ack {i} {rid} {','.join(map(str, reply.seqs))} {int(reply.duplicate)}\n")
            os.fsync(out.fileno())
        out.write("writes_done\n")
        while not Path(a.release).exists():
            time.sleep(0.05)
        last = ltm.last_seq()
        ok = follower.wait_for(last, timeout=30)
        follower.close()
        out.write(f"caught_up {int(ok)} {last} filled {follower.filled}\n")
        out.write("seen " + " ".join(map(str, seen)) + "\n")
        out.write("done\n")
    out.close()
    os._exit(0)


if __name__ == "__main__":
    _ = LtmChange  # the follower delivers LtmChange messages
    raise SystemExit(main())
