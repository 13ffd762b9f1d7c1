#!/usr/bin/env python3
"""The Dynamixel bus cycle at 1 kHz against the emulator: the driver beside a bare loop of the same SDK calls.

Usage: bench/bench_dynamixel.py [--quick] [--seconds S] [--rate HZ] [--rounds N] [--fast-sync-read] [--realtime PRIO]

The servos are ``sst_dxl_emulator`` in its own process (3 x XM430-W350, 1 Mbit/s, Return Delay Time 0), on a
pty. This process runs two loops on a fixed schedule at ``--rate``, interleaved in rounds over the same port
(the driver's, so both wait for the status packets the same way: in ``select``, see ``bus.Port``):

* ``bare``: one GroupSyncRead.txRxPacket of the 12 cycle bytes (``fastSyncRead`` with ``--fast-sync-read``) and
  one GroupSyncWrite.txPacket of three goals (changeParam x 3): the SDK calls of one cycle and nothing else;
* ``driver``: ``DynamixelBackend.read`` + ``DynamixelBackend.write`` (the same two packets, plus the unit
  conversions, the stroke check, the status decoding, the counters).

Printed side by side, for the least disturbed round of each loop (least CPU per cycle): the achieved rate,
this thread's CPU per cycle (``time.thread_time``), the jitter of the cycle starts in their slots of the
schedule (p50/p99; an overrun skips the slots it missed, counted), the cycle's wall time (p50/p99: the round
trip through the pty and the emulator, plus the CPU), the failed cycles and the rate of every round (the
spread); the ratio driver/bare CPU (aim <= 1.5); the host's load average; and the wire bound of one cycle
(bytes at 1 and 4 Mbit/s: the pty has no wire time). The emulator is Python too (about 0.1 ms of CPU per
cycle): on a loaded host its process and this one wait for a core, and the rate drops below 1 kHz;
``--realtime PRIO`` runs both under SCHED_FIFO, as a controller's loop would, and shows the loop without
that wait (the kernel's tty worker that carries the bytes through the pty still takes its turn). Exits 0.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def start_emulator() -> tuple[subprocess.Popen, str]:
    exe = Path(sys.executable).with_name("sst_dxl_emulator")
    proc = subprocess.Popen([str(exe), "--ids", "1", "2", "3", "--positions", "2348", "2448", "2548",
                             "--position-limits", "2048", "3072", "--return-delay", "0"],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    line = proc.stdout.readline()
    if not line.startswith("port: "):
        proc.kill()
        raise SystemExit(f"sst_dxl_emulator did not start: {line!r}")
    return proc, line.split(": ", 1)[1].strip()


def run_loop(cycle, rate: float, seconds: float) -> dict:
    """``cycle(k)`` on a fixed grid of slots at ``rate`` Hz for ``seconds``. A cycle starts at its slot (or late);
    a cycle that overruns skips the slots it missed (counted). Returns the achieved rate, the CPU per cycle (this
    thread, inside ``cycle`` only), the lateness of the starts in their slots (p50/p99), missed slots, failures."""
    period = 1.0 / rate
    lateness, walls, failed, missed, cpu, k = [], [], 0, 0, 0.0, 0
    t0 = time.perf_counter()
    end = t0 + seconds
    slot = 0
    while True:
        due = t0 + slot * period
        while (wait := due - time.perf_counter()) > 0:  # sleep short of the slot (time.sleep overshoots), then poll
            time.sleep(wait - 2e-4 if wait > 3e-4 else 0)
        start = time.perf_counter()
        if start >= end:
            break
        lateness.append(start - due)
        c0 = time.thread_time()
        failed += not cycle(k)
        cpu += time.thread_time() - c0
        walls.append(time.perf_counter() - start)
        k += 1
        nxt = max(slot + 1, math.ceil((time.perf_counter() - t0) / period))
        missed += nxt - slot - 1
        slot = nxt
    elapsed = time.perf_counter() - t0
    return {"rate": k / elapsed, "cpu": cpu / k, "p50": statistics.median(lateness),
            "p99": float(np.percentile(lateness, 99)), "wall50": statistics.median(walls),
            "wall99": float(np.percentile(walls, 99)), "failed": failed, "missed": missed, "n": k,
            "load": os.getloadavg()[0]}


def wire_bound() -> tuple[int, str]:
    """Bytes of one 3-axis cycle (from the framing) and the text of the bound at 1 and 4 Mbit/s."""
    from sst_kinematics.drive.dynamixel import protocol as p
    from sst_kinematics.drive.dynamixel.bus import CYCLE_LENGTH

    sync_read = len(p.packet(p.BROADCAST_ID, p.SYNC_READ, bytes(4 + 3)))
    status = len(p.status(1, 0, bytes(CYCLE_LENGTH)))
    sync_write = len(p.packet(p.BROADCAST_ID, p.SYNC_WRITE, bytes(4 + 3 * 5)))
    total = sync_read + 3 * status + sync_write
    fast_status = 8 + 3 * (CYCLE_LENGTH + 4)  # one status packet: error, id, data, CRC per servo
    fast = sync_read + fast_status + sync_write
    text = (f"wire: sync read {sync_read} B + 3 status x {status} B + sync write {sync_write} B = {total} B"
            f" = {total * 10} bits: {total * 10 / 1e3:.3f} ms at 1 Mbit/s, {total * 10 / 4e3:.3f} ms at 4 Mbit/s"
            " (+ 3 x Return Delay Time: 0 here, 1.5 ms at the factory 250); with fast_sync_read one status of"
            f" {fast_status} B: {fast} B, {fast * 10 / 1e3:.3f} / {fast * 10 / 4e3:.3f} ms")
    return total, text


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="0.3 s per loop, two rounds")
    ap.add_argument("--seconds", type=float, default=2.0, help="s per loop per round")
    ap.add_argument("--rate", type=float, default=1000.0, help="cycle rate, Hz")
    ap.add_argument("--rounds", type=int, default=4)
    ap.add_argument("--realtime", type=int, default=0, metavar="PRIO", help="run this process and the emulator"
                    " under SCHED_FIFO at PRIO (1-99; root or CAP_SYS_NICE), as a controller's loop would: other"
                    " work on the host then no longer preempts either (default 0: the normal scheduler)")
    ap.add_argument("--fast-sync-read", action="store_true", help="both loops read with Fast Sync Read (one status"
                    " packet for the three servos) instead of Sync Read")
    args = ap.parse_args(argv)
    seconds, rounds = (0.3, 2) if args.quick else (args.seconds, args.rounds)

    from dynamixel_sdk import COMM_SUCCESS, GroupSyncRead, GroupSyncWrite
    from sst_kinematics.drive.axes import DriveAxes
    from sst_kinematics.drive.backends import BACKENDS
    from sst_kinematics.drive.dynamixel import control_table as ct
    from sst_kinematics.drive.dynamixel.bus import CYCLE_LENGTH
    from sst_kinematics.drive.dynamixel.config import defaults

    if args.realtime:
        try:  # before the emulator starts: it inherits the policy
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(args.realtime))
        except (PermissionError, OSError) as exc:
            raise SystemExit(f"--realtime {args.realtime}: cannot set SCHED_FIFO ({exc}); run as root or with"
                             " CAP_SYS_NICE (or without --realtime)") from None
    proc, port = start_emulator()
    try:
        values = {**defaults(), "dynamixel.port": port, "torque_on_deactivate": "hold",
                  "dynamixel.fast_sync_read": args.fast_sync_read}
        backend = BACKENDS["dynamixel"].make(values, ("gamma_1", "gamma_2", "gamma_3"))
        backend.configure(DriveAxes(np.zeros(3), np.full(3, math.pi / 2), np.zeros(3, bool)))
        first = backend.activate(0.0)
        ph, sdk_port = backend.bus.packets, backend.bus.port
        read = GroupSyncRead(sdk_port, ph, ct.INDIRECT_DATA_1.address, CYCLE_LENGTH)
        write = GroupSyncWrite(sdk_port, ph, ct.GOAL_POSITION.address, 4)
        for i in (1, 2, 3):
            read.addParam(i)
            write.addParam(i, [0, 0, 0, 0])
        base = [2348, 2448, 2548]
        sync_read = read.fastSyncRead if args.fast_sync_read else read.txRxPacket
        home = np.array(first.position)

        # the goals (a 50-pulse ramp) made before the loops: each loop times its calls, not the ramp
        params = [[list((b + j).to_bytes(4, "little")) for b in base] for j in range(50)]
        goals = [(home + j * 2 * math.pi / 4096).tolist() for j in range(50)]

        def bare(k: int) -> bool:
            ok = sync_read() == COMM_SUCCESS
            for i, param in zip((1, 2, 3), params[k % 50]):
                write.changeParam(i, param)
            write.txPacket()
            return ok

        def driver(k: int) -> bool:
            reading = backend.read(0.0)
            backend.write(goals[k % 50])
            return all(s.ok for s in reading.status)

        results: dict[str, list[dict]] = {"bare": [], "driver": []}
        for _ in range(rounds):
            for name, fn in (("bare", bare), ("driver", driver)):
                results[name].append(run_loop(fn, args.rate, seconds))
        backend.deactivate()
        backend.cleanup()
    finally:
        proc.communicate("quit\n", timeout=10)

    what = "fast sync read" if args.fast_sync_read else "sync read"
    sched = f", SCHED_FIFO {args.realtime}" if args.realtime else ""
    print(f"3-axis Dynamixel bus cycle (1 {what} + 1 sync write) at {args.rate:g} Hz against sst_dxl_emulator,"
          f" {rounds} round(s) x {seconds:g} s per loop, load average {os.getloadavg()[0]:.2f} ({os.cpu_count()} cores)"
          f"{sched}")
    print(f"{'loop':8} {'rate Hz':>9} {'CPU/cycle us':>13} {'jitter p50 us':>14} {'p99 us':>7} {'cycle p50 us':>13}"
          f" {'p99 us':>7} {'missed slots':>13} {'failed':>7} {'rate, all rounds':>17}")
    best = {}
    for name, rs in results.items():
        r = min(rs, key=lambda x: x["cpu"])  # the least disturbed round of each (a loaded host)
        best[name] = r
        spread = f"{min(x['rate'] for x in rs):.0f}-{max(x['rate'] for x in rs):.0f}"
        print(f"{name:8} {r['rate']:9.1f} {r['cpu'] * 1e6:13.1f} {r['p50'] * 1e6:14.1f} {r['p99'] * 1e6:7.1f}"
              f" {r['wall50'] * 1e6:13.1f} {r['wall99'] * 1e6:7.1f} {r['missed']:13d} {r['failed']:7d} {spread:>17}")
    ratio = best["driver"]["cpu"] / best["bare"]["cpu"]
    print(f"ratio driver/bare CPU per cycle: {ratio:.2f} (aim <= 1.5)")
    print(f"achieved/target rate: driver {best['driver']['rate'] / args.rate:.2f}, bare"
          f" {best['bare']['rate'] / args.rate:.2f}")
    print(wire_bound()[1])
    return 0


if __name__ == "__main__":
    sys.exit(main())
