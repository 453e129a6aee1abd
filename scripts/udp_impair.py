#!/usr/bin/env python3
"""A UDP impairment proxy for the plant link: drop, duplicate, reorder and delay datagrams.

It sits between the autopilot and the plant:

    sitl --instance N --speed max --log truth.csv                  # the plant on 4560+N
    scripts/udp_impair.py --listen 127.0.0.1:24600 --target 127.0.0.1:4560+N --dup 0.05
    autopilot run --instance N --sim 127.0.0.1:24600 --takeoff 5   # the autopilot, via the proxy

The client is whoever last sent to --listen (the autopilot); the target sees the proxy's own
socket as its peer. Every impairment applies per datagram and per direction (`--direction`):

  --drop P      lose it
  --dup P       send it twice
  --reorder P   hold it back and send it after the next datagram of its direction (or after
                --reorder-hold-ms if none comes)
  --delay P     send it LO..HI ms late (--delay-ms LO-HI, default 60-120), the others pass it

Decisions come from one seeded random stream per direction (--seed), so a run's impairments
are reproducible for a given sequence of datagrams. On SIGINT/SIGTERM, or after --duration
seconds, it prints one line of counters per direction (and writes them to --stats as JSON).

Pure standard library: runs with any python3.
"""

from __future__ import annotations

import argparse
import heapq
import json
import random
import select
import signal
import socket
import sys
import time
from dataclasses import asdict, dataclass, field

MAX_DATAGRAM = 65_536


def endpoint(text: str) -> tuple:
    host, _, port = text.rpartition(":")
    if not host or not port.isdigit():
        raise argparse.ArgumentTypeError(f"{text!r}: expected HOST:PORT")
    return host, int(port)


def probability(text: str) -> float:
    p = float(text)
    if not 0.0 <= p <= 1.0:
        raise argparse.ArgumentTypeError(f"{text}: a probability is in [0, 1]")
    return p


def delay_range(text: str) -> tuple:
    lo, _, hi = text.partition("-")
    lo, hi = float(lo), float(hi or lo)
    if not 0.0 <= lo <= hi <= 60_000.0:
        raise argparse.ArgumentTypeError(f"{text}: expected LO-HI milliseconds, 0 <= LO <= HI")
    return lo / 1e3, hi / 1e3


@dataclass
class Counters:
    forwarded: int = 0
    dropped: int = 0
    duplicated: int = 0
    reordered: int = 0
    delayed: int = 0


@dataclass
class Direction:
    """One way through the proxy: its impairments, random stream and counters."""

    name: str
    drop: float
    dup: float
    reorder: float
    delay: float
    delay_s: tuple
    rng: random.Random
    counters: Counters = field(default_factory=Counters)
    held: object = None  # (bytes, release time) of a datagram held back for reordering


class Proxy:
    def __init__(self, args):
        self.args = args
        self.client_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.client_sock.bind(args.listen)
        self.target_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.target_sock.bind((args.listen[0], 0))
        self.target = args.target
        self.client = None
        self.queue = []  # (release time, seq, socket, bytes, address) of delayed datagrams
        self.seq = 0
        up = args.direction in ("both", "to-target")
        down = args.direction in ("both", "to-client")

        def direction(name, on, stream):
            rates = (args.drop, args.dup, args.reorder, args.delay) if on else (0.0, 0.0, 0.0, 0.0)
            return Direction(name, *rates, args.delay_ms, random.Random(f"{args.seed}:{stream}"))

        self.to_target = direction("to-target", up, 1)
        self.to_client = direction("to-client", down, 2)

    def send(self, sock, data, addr):
        try:
            sock.sendto(data, addr)
        except OSError:
            pass  # a peer not (yet) listening: like a loss on the wire

    def later(self, when, sock, data, addr):
        self.seq += 1
        heapq.heappush(self.queue, (when, self.seq, sock, data, addr))

    def impair(self, d: Direction, sock, data, addr, now):
        """Forwards one datagram through direction `d`."""
        r = d.rng.random()
        # One draw picks at most one impairment, in this order of the unit interval.
        choice = "forward"
        for name, edge in (("drop", d.drop), ("dup", d.dup), ("reorder", d.reorder), ("delay", d.delay)):
            if r < edge:
                choice = name
                break
            r -= edge
        # Something held back for reordering: this one overtakes it, then it goes.
        held, d.held = (d.held[0] if d.held is not None else None), None
        if choice == "reorder" and held is not None:
            choice = "forward"
        if choice == "drop":
            d.counters.dropped += 1
        elif choice == "dup":
            d.counters.duplicated += 1
            self.send(sock, data, addr)
            self.send(sock, data, addr)
        elif choice == "reorder":
            d.counters.reordered += 1
            d.held = (data, now + self.args.reorder_hold_ms / 1e3)
        elif choice == "delay":
            d.counters.delayed += 1
            lo, hi = d.delay_s
            self.later(now + d.rng.uniform(lo, hi), sock, data, addr)
        else:
            d.counters.forwarded += 1
            self.send(sock, data, addr)
        if held is not None:
            self.send(sock, held, addr)

    def release(self, now):
        """Sends what is due: delayed datagrams and reorder holds that waited long enough."""
        while self.queue and self.queue[0][0] <= now:
            _, _, sock, data, addr = heapq.heappop(self.queue)
            self.send(sock, data, addr)
        for d, sock, addr in ((self.to_target, self.target_sock, self.target),
                              (self.to_client, self.client_sock, self.client)):
            if d.held is not None and d.held[1] <= now and addr is not None:
                self.send(sock, d.held[0], addr)
                d.held = None

    def next_wakeup(self, now):
        times = [q[0] for q in self.queue[:1]]
        times += [d.held[1] for d in (self.to_target, self.to_client) if d.held is not None]
        return max(0.0, min(times) - now) if times else 0.1

    def run(self, stop):
        end = time.monotonic() + self.args.duration if self.args.duration else None
        while not stop["now"]:
            now = time.monotonic()
            if end is not None and now >= end:
                break
            try:
                ready, _, _ = select.select([self.client_sock, self.target_sock], [], [], self.next_wakeup(now))
            except InterruptedError:
                continue
            now = time.monotonic()
            for sock in ready:
                try:
                    data, addr = sock.recvfrom(MAX_DATAGRAM)
                except OSError:
                    continue  # ICMP port unreachable from a peer that is gone
                if sock is self.client_sock:
                    self.client = addr
                    self.impair(self.to_target, self.target_sock, data, self.target, now)
                elif addr == self.target and self.client is not None:
                    self.impair(self.to_client, self.client_sock, data, self.client, now)
            self.release(now)

    def report(self):
        stats = {d.name: asdict(d.counters) for d in (self.to_target, self.to_client)}
        for name, c in stats.items():
            print(f"udp_impair: {name}: " + " ".join(f"{k}={v}" for k, v in c.items()), flush=True)
        if self.args.stats:
            with open(self.args.stats, "w") as f:
                json.dump(stats, f)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--listen", type=endpoint, required=True, help="HOST:PORT the autopilot sends to")
    p.add_argument("--target", type=endpoint, required=True, help="HOST:PORT of the plant")
    p.add_argument("--drop", type=probability, default=0.0)
    p.add_argument("--dup", type=probability, default=0.0)
    p.add_argument("--reorder", type=probability, default=0.0)
    p.add_argument("--delay", type=probability, default=0.0)
    p.add_argument("--delay-ms", type=delay_range, default=(0.06, 0.12), metavar="LO-HI")
    p.add_argument("--reorder-hold-ms", type=float, default=10.0)
    p.add_argument("--direction", choices=("both", "to-target", "to-client"), default="both",
                   help="which way the impairments apply (to-client: the plant's datagrams)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--duration", type=float, default=0.0, help="stop after this many seconds (0: never)")
    p.add_argument("--stats", help="write the counters here as JSON on exit")
    args = p.parse_args(argv)
    if args.drop + args.dup + args.reorder + args.delay > 1.0:
        p.error("the rates add up to more than 1")
    proxy = Proxy(args)
    stop = {"now": False}

    def on_signal(_sig, _frame):
        stop["now"] = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    print(f"udp_impair: {args.listen[0]}:{args.listen[1]} <-> {args.target[0]}:{args.target[1]}", flush=True)
    proxy.run(stop)
    proxy.report()
    return 0


if __name__ == "__main__":
    sys.exit(main())
