"""Decompression bombs against ``binpick serve``: memory stays bounded, bombs are refused at once,
an honest plan in between is served in its normal time.

Run:  python benchmarks/bench_admission.py [--bombs 4] [--rounds 3] [--attacker process|thread]
      [--attacker-nice N] [--json out.json]

Starts ``binpick serve`` on a free port; in each round it sends one honest plan alone, then
``--bombs`` concurrent bombs (each a ~1 MB request: a valid 20,000 x 20,000 16-bit PNG of zeros,
or a ``.npy`` claiming 15,000 x 15,000 float32, made without holding either whole) with one honest
plan beside them.  The bombs come from another process, as an attacker's do (``--attacker
thread``: from threads of this one, whose work then shares the honest client's interpreter lock);
on a one-machine test the attacker's work shares the server's cores; ``--attacker-nice N`` runs
the attacker's process at that niceness, standing in for an attacker on another machine, whose own
work takes nothing from the server (the kernel's share of receiving the bombs stays here).  It reports the bombs'
statuses and slowest answer, the honest plan's median round trip alone and beside the bombs, and
the server's peak resident memory (sampled every 10 ms).
"""

from __future__ import annotations

import argparse
import base64
import json
import multiprocessing
import os
import socket
import struct
import tempfile
import threading
import time
import urllib.error
import urllib.request
import zlib
from pathlib import Path

import numpy as np
import psutil
from bench_serve import start_server, write_frame

from binpick.info import machine
from binpick.serve.client import PlanClient


def png_of_zeros(width: int, height: int) -> bytes:
    """A valid 16-bit grey PNG of zeros, compressed row by row (a few hundred bytes of memory a row)."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    compressor, row, parts = zlib.compressobj(9), b"\x00" * (1 + 2 * width), []
    for _ in range(height):
        parts.append(compressor.compress(row))
    parts.append(compressor.flush())
    header = struct.pack(">IIBBBBB", width, height, 16, 0, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", b"".join(parts)) + chunk(b"IEND", b"")


def npy_of_zeros(side: int) -> bytes:
    """A ``.npy`` header claiming (side, side) float32; the body is zlib-compressible zeros, not sent whole."""
    header = f"{{'descr': '<f4', 'fortran_order': False, 'shape': ({side}, {side}), }}".encode()
    header += b" " * (63 - (10 + len(header)) % 64) + b"\n"
    return b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header + b"\x00" * 1024


def post(url: str, body: dict | bytes) -> tuple[int, float]:
    """(HTTP status, round trip [s]) of one plan request; ``body`` a request, or its JSON already encoded."""
    data = body if isinstance(body, bytes) else json.dumps(body).encode()
    request = urllib.request.Request(
        url + "/plan", data=data, method="POST", headers={"Content-Type": "application/json"}
    )
    started = time.perf_counter()
    try:
        with urllib.request.urlopen(request, timeout=120) as response:
            response.read()
            status = response.status
    except urllib.error.HTTPError as error:
        status = error.code
    return status, time.perf_counter() - started


def peak_rss(pid: int, stop: threading.Event, out: list) -> None:
    process, peak = psutil.Process(pid), 0
    while not stop.is_set():
        peak = max(peak, process.memory_info().rss)
        time.sleep(0.01)
    out.append(peak)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bombs", type=int, default=4)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--attacker", default="process", choices=["process", "thread"])
    parser.add_argument("--attacker-nice", type=int, default=0, help="the attacker process's niceness (0-19)")
    parser.add_argument("--json")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder, socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
        probe.close()
        honest = write_frame(Path(folder), "small")
        server = start_server(port)
        url = f"http://127.0.0.1:{port}"
        try:
            report = run_rounds(url, server.pid, honest, args)
        finally:
            server.terminate()
            server.wait()
    report["machine"] = machine()
    print(json.dumps(report, indent=2))
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2) + "\n")


def fire(url: str, bodies: list[bytes]) -> list[tuple[int, float]]:
    """Post every body at once (a thread each); their (status, seconds)."""
    answers = []
    threads = [threading.Thread(target=lambda b=body: answers.append(post(url, b))) for body in bodies]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    return answers


def attacker(url: str, bodies: list[bytes], jobs, answers, niceness: int = 0) -> None:
    """Another process (at ``niceness``): on each job, fire the bombs; None ends it."""
    os.nice(niceness)
    while jobs.get() is not None:
        answers.put(fire(url, bodies))


def run_rounds(url: str, pid: int, honest: dict, args) -> dict:
    post(url, honest)  # warm the planner for this request's settings
    png = {**honest, "depth": {"format": "png", "data": base64.b64encode(png_of_zeros(20000, 20000)).decode()}}
    npy = {**honest, "depth": {"format": "npy", "data": base64.b64encode(npy_of_zeros(15000)).decode()}}
    # Encoded once here: an attacker's JSON encoding is not work of the machine under test.
    bodies = [json.dumps(png if k % 2 == 0 else npy).encode() for k in range(args.bombs)]
    alone, beside, bombs, stop, peaks = [], [], [], threading.Event(), []
    sampler = threading.Thread(target=peak_rss, args=(pid, stop, peaks))
    sampler.start()
    jobs, answers = multiprocessing.Queue(), multiprocessing.Queue()
    other = multiprocessing.Process(target=attacker, args=(url, bodies, jobs, answers, args.attacker_nice), daemon=True)
    if args.attacker == "process":
        other.start()
    for _ in range(args.rounds):  # alone and beside the bombs in turn: a load that drifts hits both alike
        alone.append(post(url, honest)[1])
        if args.attacker == "process":
            jobs.put(1)
            beside.append(post(url, honest)[1])
            bombs += answers.get()
        else:
            sender = threading.Thread(target=lambda answered=bombs: answered.extend(fire(url, bodies)))
            sender.start()
            beside.append(post(url, honest)[1])
            sender.join()
    if args.attacker == "process":
        jobs.put(None)
        other.join()
    stop.set()
    sampler.join()
    return {
        "request_mb": {"png": len(json.dumps(png)) / 1e6, "npy": len(json.dumps(npy)) / 1e6},
        "bomb_statuses": sorted({status for status, _ in bombs}),
        "bomb_seconds_max": max(seconds for _, seconds in bombs),
        "honest_alone_ms_median": 1e3 * float(np.median(alone)),
        "honest_beside_bombs_ms_median": 1e3 * float(np.median(beside)),
        "server_peak_rss_gb": peaks[0] / 1e9,
        "client_check": PlanClient(url).health()["status"],
        "attacker": {"kind": args.attacker, "niceness": args.attacker_nice, "rounds": args.rounds},
    }


if __name__ == "__main__":
    main()
