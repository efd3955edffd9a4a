"""The planning service on localhost: round trip against the warm plan, and a bounded load test.

Run:  python benchmarks/bench_serve.py [--frame small|large|real] [--sequential 50] [--clients 4]
      [--requests 250] [--http auto h11] [--cells 2 --threads 1] [--json out.json]

Starts ``binpick serve`` in a subprocess on a free port, sends one synthetic frame of
:data:`binpick.eval.timing.FRAMES` (written to files as a camera would give them; ``real``: a
RealSense SR300 tote frame of ``../shared/realdata/arc`` with its hand-fitted bin) and reports:
the median round trip of ``--sequential`` requests one after another, beside the median plan time
the server itself measured for them (``timing_ms.overall``: the warm plan; for the real frame also
as an upload, ``POST /plan/upload``: the images as files, no base64; and as arrays, as a camera
driver holds them: ``PlanClient.plan_arrays``, ``.npy`` files, nothing encoded or decoded), and then ``--clients``
concurrent clients sending ``--requests`` each (p50, p99, errors, throughput).  With ``--cells N``,
then N servers with ``--threads`` each (one per cell of a machine that serves several), one client
per server, all at once: each cell's p50 and the requests per second of all of them together.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from binpick import config  # noqa: E402
from binpick.camera import Camera, D435_640x480, look_at  # noqa: E402
from binpick.errors import ServiceError  # noqa: E402
from binpick.eval.timing import FRAMES  # noqa: E402
from binpick.info import machine  # noqa: E402
from binpick.serve.client import PlanClient, array_request, plan_request, upload_request  # noqa: E402
from binpick.synthetic import SyntheticScene  # noqa: E402


def write_frame(folder: Path, name: str, depth_format: str = "png") -> dict:
    """The frame ``name`` as files (depth as a 16-bit PNG in mm, or ``npy`` float32 metres; colour
    PNG); returns the plan request body for them."""
    bin, count, height = FRAMES[name]
    scene = SyntheticScene.random(np.random.default_rng(0), count, bin)
    camera = Camera(D435_640x480, look_at((0.0, 0.0, height), (0.0, 0.0, 0.0)))
    frame = scene.render(camera)
    cv2.imwrite(str(folder / "depth.png"), np.nan_to_num(frame.depth * 1000.0, nan=0.0).round().astype(np.uint16))
    np.save(folder / "depth.npy", frame.depth.astype(np.float32))
    cv2.imwrite(str(folder / "color.png"), cv2.cvtColor(frame.color, cv2.COLOR_RGB2BGR))
    config.save(camera.intrinsics, folder / "intrinsics.json")
    (folder / "pose.json").write_text(json.dumps({"T_world_cam": camera.T_world_cam.tolist()}))
    config.save(bin, folder / "bin.json")
    return plan_request(
        folder / f"depth.{depth_format}",
        "mm" if depth_format == "png" else "m",
        folder / "intrinsics.json",
        color=folder / "color.png",
        pose=folder / "pose.json",
        bin=folder / "bin.json",
        grasps=1,
    )


REAL = Path(__file__).resolve().parents[1] / ".." / "shared" / "realdata" / "arc" / "parallel-jaw-grasping_"
REAL_BIN = Path(__file__).resolve().parents[1] / "tests" / "data" / "arc_camera0_bin.json"


def real_request(upload: bool = False):
    """The plan request of the real frame (input-0 of camera 0, depth in 0.1 mm); ``upload``: the
    (request, files) of ``POST /plan/upload`` instead."""
    files = {name: Path(f"{REAL}{name}") for name in ("input-0.depth.png", "input-0.color.png")}
    make = upload_request if upload else plan_request
    return make(
        files["input-0.depth.png"],
        "0.1mm",
        Path(f"{REAL}camera-0.intrinsics.txt"),
        color=files["input-0.color.png"],
        pose=Path(f"{REAL}camera-0.pose.txt"),
        bin=REAL_BIN,
        grasps=1,
    )


def real_arrays():
    """The real frame's (request, files) of ``POST /plan/upload`` as a camera driver would send it:
    the images decoded once, before the clock (arrays, sent as ``.npy`` files)."""
    request, files = real_request(upload=True)
    depth = cv2.imdecode(np.frombuffer(files["depth"], np.uint8), cv2.IMREAD_UNCHANGED)
    color = cv2.cvtColor(cv2.imdecode(np.frombuffer(files["color"], np.uint8), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
    options = {key: request[key] for key in ("pose", "bin", "grasps", "mode", "fallback", "lateral")}
    return array_request(depth, request["depth_unit"], request["intrinsics"], color, **options)


def start_server(port: int, http: str = "auto", threads: int | None = None) -> subprocess.Popen:
    """``binpick serve`` on ``port``; with another ``http`` than ``auto``, the same server with that
    HTTP protocol of uvicorn (``h11``: the pure-Python one, what uvicorn uses without httptools)."""
    command = [sys.executable, "-m", "binpick", "serve", "--port", str(port), "--max-queue", "16"]
    command += ["--threads", str(threads)] if threads else []
    if http != "auto":
        code = (
            "from binpick.serve.app import run_server; from binpick.serve.service import ServeConfig; "
            f"run_server(ServeConfig(port={port}, max_queue=16), http={http!r})"
        )
        command = [sys.executable, "-c", code]
    server = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    client = PlanClient(f"http://127.0.0.1:{port}")
    for _ in range(600):
        try:
            client.health()
            return server
        except ServiceError:
            if server.poll() is not None:
                raise SystemExit(f"binpick serve stopped: {server.stderr.read()}") from None
            time.sleep(0.1)
    raise SystemExit("binpick serve did not come up in 60 s")


def sequential(client: PlanClient, request, count: int) -> dict:
    """Round trips of ``count`` plans one after another; ``request`` a body, or (request, files) for an upload."""
    trips, plans = [], []
    for _ in range(count):
        started = time.perf_counter()
        answer = client.plan_upload(*request) if isinstance(request, tuple) else client.plan(request)
        trips.append(1e3 * (time.perf_counter() - started))
        plans.append(answer["timing_ms"]["overall"])
    trip, plan = float(np.median(trips)), float(np.median(plans))
    return {"requests": count, "round_trip_ms_median": trip, "plan_ms_median": plan, "overhead_ms": trip - plan}


def load(url: str, request: dict, clients: int, requests: int) -> dict:
    latencies, errors = [], []

    def one_client():
        client = PlanClient(url, timeout=120.0)
        for _ in range(requests):
            started = time.perf_counter()
            try:
                client.plan(request)
                latencies.append(1e3 * (time.perf_counter() - started))
            except ServiceError as error:
                errors.append(str(error))

    started = time.perf_counter()
    threads = [threading.Thread(target=one_client) for _ in range(clients)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    seconds = time.perf_counter() - started
    p50, p99 = np.percentile(latencies, [50, 99]) if latencies else (float("nan"), float("nan"))
    return {
        "clients": clients,
        "requests_each": requests,
        "ok": len(latencies),
        "errors": len(errors),
        "first_error": errors[0] if errors else None,
        "p50_ms": float(p50),
        "p99_ms": float(p99),
        "requests_per_s": len(latencies) / seconds,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frame", default="large", choices=[*FRAMES, "real"])
    parser.add_argument("--depth-format", default="png", choices=["png", "npy"])
    parser.add_argument("--sequential", type=int, default=50)
    parser.add_argument("--clients", type=int, default=4)
    parser.add_argument("--requests", type=int, default=250)
    parser.add_argument(
        "--http",
        nargs="+",
        default=["auto"],
        choices=["auto", "h11", "httptools"],
        help="uvicorn HTTP protocols to compare, one server each in turn (the load test runs on the first)",
    )
    parser.add_argument("--cells", type=int, default=0, help="then this many servers at once, a client each")
    parser.add_argument("--threads", type=int, default=1, help="ONNX Runtime threads of each of --cells' servers")
    parser.add_argument("--json", help="also write the report to this file")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as scratch:
        request = real_request() if args.frame == "real" else write_frame(Path(scratch), args.frame, args.depth_format)
    report = {"frame": args.frame, "depth_format": args.depth_format, "by_http": {}}
    for index, http in enumerate(args.http):
        with _server(http) as url:
            report["by_http"][http] = trip = sequential(PlanClient(url), request, args.sequential)
            print(
                f"{args.frame}, http {http}: round trip {trip['round_trip_ms_median']:.1f} ms median, warm plan "
                f"{trip['plan_ms_median']:.1f} ms: {trip['overhead_ms']:.1f} ms over it"
            )
            if index == 0 and args.frame == "real":  # the same frame as files of a multipart body
                report["upload"] = up = sequential(PlanClient(url), real_request(upload=True), args.sequential)
                print(f"real, upload: round trip {up['round_trip_ms_median']:.1f} ms, {up['overhead_ms']:.1f} ms over")
                report["arrays"] = arr = sequential(PlanClient(url), real_arrays(), args.sequential)
                print(
                    f"real, arrays (plan_arrays: .npy upload): round trip {arr['round_trip_ms_median']:.1f} ms, "
                    f"{arr['overhead_ms']:.1f} ms over"
                )
            if index == 0:
                report["sequential"], report["load"] = trip, load(url, request, args.clients, args.requests)
                print(
                    f"load: {args.clients} clients x {args.requests} requests: {report['load']['ok']} ok, "
                    f"{report['load']['errors']} errors, p50 {report['load']['p50_ms']:.0f} ms, p99 "
                    f"{report['load']['p99_ms']:.0f} ms, {report['load']['requests_per_s']:.1f} requests/s"
                )
    if args.cells:
        report["cells"] = together = cells(request, args.cells, args.threads, args.requests)
        p50s = ", ".join(f"{row['p50_ms']:.0f}" for row in together["each"])
        print(
            f"{args.cells} servers x --threads {args.threads}, a client each: p50 {p50s} ms, "
            f"{together['requests_per_s']:.1f} requests/s together"
        )
    report["machine"] = machine()
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2) + "\n")


def cells(request: dict, count: int, threads: int, requests: int) -> dict:
    """``count`` servers with ``threads`` each, one client per server, all at once (see the module docstring)."""
    with contextlib.ExitStack() as stack:
        urls = [stack.enter_context(_server("auto", threads)) for _ in range(count)]
        for url in urls:
            sequential(PlanClient(url), request, 3)  # warm each before the clock starts
        rows = [None] * count
        started = time.perf_counter()
        workers = [
            threading.Thread(target=lambda k=k: rows.__setitem__(k, load(urls[k], request, 1, requests)))
            for k in range(count)
        ]
        for worker in workers:
            worker.start()
        for worker in workers:
            worker.join()
        seconds = time.perf_counter() - started
    ok = sum(row["ok"] for row in rows)
    return {"servers": count, "threads_each": threads, "each": rows, "requests_per_s": ok / seconds}


@contextlib.contextmanager
def _server(http: str, threads: int | None = None):
    """A server on a free port (see :func:`start_server`) for the ``with`` block; yields its URL."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    server = start_server(port, http, threads)
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        server.terminate()
        server.wait(timeout=10)


if __name__ == "__main__":
    main()
