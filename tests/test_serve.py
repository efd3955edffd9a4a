"""The planning service: a real uvicorn server on localhost, the real client and the real CLI."""

import base64
import contextlib
import io
import json
import socket
import threading
import time
import urllib.request

import numpy as np
import pytest

pytest.importorskip("fastapi")
uvicorn = pytest.importorskip("uvicorn")

from binpick.cli import main  # noqa: E402
from binpick.errors import ServiceError  # noqa: E402
from binpick.serve.app import create_app  # noqa: E402
from binpick.serve.client import PlanClient, plan_request  # noqa: E402
from binpick.serve.service import PlanningService, ServeConfig  # noqa: E402

TOKEN = "s3cret"


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@contextlib.contextmanager
def running(settings: ServeConfig):
    """A warm service behind a real uvicorn server in a thread; yields its URL."""
    service = PlanningService(settings, log=lambda message: None)
    service.warm_up()
    server = uvicorn.Server(
        uvicorn.Config(create_app(service), host=settings.host, port=settings.port, log_level="error")
    )
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    while not server.started:
        time.sleep(0.02)
    try:
        yield f"http://{settings.host}:{settings.port}"
    finally:
        server.should_exit = True
        thread.join(timeout=10)


@pytest.fixture(scope="module")
def server():
    with running(ServeConfig(port=_free_port(), token=TOKEN, max_request_mb=4.0)) as url:
        yield url


def request_for(files, **options) -> dict:
    return plan_request(
        files / "depth.png",
        "mm",
        files / "intrinsics.json",
        color=files / "color.png",
        pose=files / "pose.json",
        bin=files / "bin.json",
        **options,
    )


def plan_argv(files, *extra) -> list[str]:
    """``binpick plan`` on the frame files, with ``extra`` options."""
    options = [
        ("--depth", "depth.png"),
        ("--intrinsics", "intrinsics.json"),
        ("--color", "color.png"),
        ("--pose", "pose.json"),
        ("--bin", "bin.json"),
    ]
    return [
        "plan",
        "--depth-unit",
        "mm",
        *[part for flag, name in options for part in (flag, str(files / name))],
        *extra,
    ]


def local_plan(files, *extra) -> dict:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(plan_argv(files, "--json", *extra)) == 0
    return json.loads(out.getvalue())


def raw_post(url: str, route: str, body: bytes, token: str | None = TOKEN) -> tuple[int, dict]:
    request = urllib.request.Request(
        url + route, data=body, method="POST", headers={"Content-Type": "application/json"}
    )
    if token:
        request.add_header("Authorization", f"Bearer {token}")
    try:
        with urllib.request.urlopen(request, timeout=30) as response:
            return response.status, json.loads(response.read())
    except urllib.error.HTTPError as error:
        return error.code, json.loads(error.read())


def test_health_info_and_the_openapi_schema(server):
    client = PlanClient(server, TOKEN)
    assert client.health()["status"] == "ok"
    assert client.info()["model_card"]["network"]["name"] == "fast"
    with urllib.request.urlopen(server + "/openapi.json") as response:
        schema = json.loads(response.read())
    assert {"/plan", "/outcome", "/health", "/info"} <= set(schema["paths"])
    assert "PlanRequest" in schema["components"]["schemas"]


def test_the_server_plans_what_the_cli_plans(server, frame_files):
    served = PlanClient(server, TOKEN).plan(request_for(frame_files))
    local = local_plan(frame_files)
    assert served["grasps"], "the synthetic bin has graspable objects"
    assert set(served) == set(local) - {"camera_format"} | {"session"}  # the server only ever gets our JSON
    for ours, theirs in zip(served["grasps"], local["grasps"], strict=True):
        assert ours["index"] == theirs["index"]
        np.testing.assert_allclose(ours["T_world_grasp"], theirs["T_world_grasp"], atol=1e-12)
    assert served["gripper"] == local["gripper"] and served["planner"] == local["planner"]


def test_a_base_pose_gives_every_grasp_its_robot_waypoints(server, frame_files):
    base = np.eye(4)
    base[:3, 3] = (0.5, 0.0, 0.1)
    served = PlanClient(server, TOKEN).plan({**request_for(frame_files), "base_pose": base.tolist()})
    for grasp in served["grasps"]:
        np.testing.assert_allclose(grasp["robot"]["T_base_grasp"], base @ np.array(grasp["T_world_grasp"]), atol=1e-9)
        assert [w["name"] for w in grasp["robot"]["waypoints"]] == ["pre_grasp", "grasp", "lift", "retreat"]


def test_plan_with_server_flag_prints_the_same_json(server, frame_files):
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(plan_argv(frame_files, "--server", server, "--token", TOKEN, "--json"))
    assert code == 0
    served = [g["index"] for g in json.loads(out.getvalue())["grasps"]]
    assert served == [g["index"] for g in local_plan(frame_files)["grasps"]]


def test_a_gripper_preset_goes_by_name_and_plans_as_the_cli_does(server, frame_files):
    served = PlanClient(server, TOKEN).plan(request_for(frame_files, gripper="robotiq-2f-85"))
    assert request_for(frame_files, gripper="robotiq-2f-85")["gripper"] == "robotiq-2f-85"
    local = local_plan(frame_files, "--gripper", "robotiq-2f-85")
    assert served["gripper"] == local["gripper"] and served["gripper"]["max_stroke"] == 0.085
    assert [g["index"] for g in served["grasps"]] == [g["index"] for g in local["grasps"]]


def test_a_session_avoids_a_reported_failure(server, frame_files):
    client = PlanClient(server, TOKEN)
    first = client.plan(request_for(frame_files, session="cell-1", grasps=1))
    assert client.outcome("cell-1", success=False)["failures_since_success"] == 1
    second = client.plan(request_for(frame_files, session="cell-1", grasps=1))
    failed, now = first["grasps"][0]["pose_plane"], second["grasps"][0]["pose_plane"]
    radius = second["planner"]["avoid_radius"]
    assert np.hypot(now["x"] - failed["x"], now["y"] - failed["y"]) > radius  # the failure is avoided
    assert client.outcome("cell-1", success=True)["failures_since_success"] == 0
    with pytest.raises(ServiceError, match="404.*no plan"):
        client.outcome("never-planned", success=True)


def _png_header(width: int, height: int) -> str:
    """base64 of a PNG signature and IHDR chunk naming ``width`` x ``height`` 16-bit grey, and no pixels."""
    ihdr = width.to_bytes(4, "big") + height.to_bytes(4, "big") + bytes([16, 0, 0, 0, 0])
    return base64.b64encode(b"\x89PNG\r\n\x1a\n" + (13).to_bytes(4, "big") + b"IHDR" + ihdr + b"\0" * 4).decode()


@pytest.mark.parametrize(
    "change, status, words",
    [
        (lambda r: {**r, "depth_unit": "furlong"}, 400, "unknown depth unit"),
        (lambda r: {**r, "depth": {"format": "png", "data": base64.b64encode(b"not a png").decode()}}, 400, "image"),
        (lambda r: {**r, "depth": {"format": "png", "data": "@@@"}}, 400, "base64"),
        (lambda r: {**r, "intrinsics": {**r["intrinsics"], "width": 320}}, 400, "intrinsics"),
        (lambda r: {k: v for k, v in r.items() if k != "intrinsics"}, 422, "intrinsics"),
        (lambda r: {**r, "gripper": {"finger_length": -1.0}}, 400, "gripper"),
        (lambda r: {**r, "gripper": "no-such-gripper"}, 400, "unknown gripper preset"),
        (lambda r: {**r, "lateral": "learned"}, 400, "no lateral variants"),
        (lambda r: {**r, "extra": 1}, 422, "extra"),
        # A few bytes that claim a 20,000 x 20,000 image: refused from the header, never decoded.
        (lambda r: {**r, "depth": {"format": "png", "data": _png_header(20000, 20000)}}, 400, "more than any depth"),
        (lambda r: {**r, "depth": {"format": "png", "data": _png_header(320, 240)}}, 400, "is 320x240, but the camera"),
        (lambda r: {**r, "color": {"format": "png", "data": _png_header(30000, 20000)}}, 400, "more than any depth"),
        # A legal 5 x 5 m bin: refused before it holds the planner for a minute.
        (lambda r: {**r, "bin": {**r["bin"], "inner_size": [5.0, 5.0]}}, 400, "inner area 25.00 m^2 is over"),
        (lambda r: {**r, "bin": {**r["bin"], "inner_size": [float("nan"), 0.2]}}, 400, "inner_size"),
    ],
)
def test_bad_requests_get_a_4xx_with_one_line_and_the_server_keeps_serving(server, frame_files, change, status, words):
    code, body = raw_post(server, "/plan", json.dumps(change(request_for(frame_files))).encode())
    assert code == status and words in body["detail"] and "\n" not in body["detail"]
    assert PlanClient(server, TOKEN).health()["status"] == "ok"


def test_token_body_limit_and_broken_json(server, frame_files):
    body = json.dumps(request_for(frame_files)).encode()
    assert raw_post(server, "/plan", body, token=None)[0] == 401
    assert raw_post(server, "/plan", body, token="wrong")[0] == 401
    code, answer = raw_post(server, "/plan", b'{"depth": "' + b"A" * 5_000_000 + b'"}')
    assert code == 413 and "MB" in answer["detail"]
    assert raw_post(server, "/plan", b"{not json")[0] == 422
    assert PlanClient(server, TOKEN).health()["status"] == "ok"


def test_an_overloaded_server_answers_503_and_recovers(frame_files):
    with running(ServeConfig(port=_free_port(), max_queue=0)) as url:
        body = json.dumps(request_for(frame_files)).encode()
        codes = []
        threads = [
            threading.Thread(target=lambda: codes.append(raw_post(url, "/plan", body, None)[0])) for _ in range(6)
        ]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
        assert 200 in codes and 503 in codes and set(codes) <= {200, 503}
        assert raw_post(url, "/plan", body, None)[0] == 200


def test_a_body_that_stops_half_way_is_answered_408_and_the_server_keeps_serving(frame_files):
    with running(ServeConfig(port=_free_port(), read_timeout_s=0.5)) as url:
        host, port = url.removeprefix("http://").split(":")
        with socket.create_connection((host, int(port)), timeout=30) as stalled:
            stalled.sendall(b"POST /plan HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n")
            stalled.sendall(b'Content-Length: 1000\r\n\r\n{"depth": ')  # ... and nothing more
            answer = stalled.recv(4096).decode()
        assert answer.startswith("HTTP/1.1 408") and "stopped arriving for 0.5 s" in answer
        assert raw_post(url, "/plan", json.dumps(request_for(frame_files)).encode(), None)[0] == 200


def test_no_open_bind_without_a_token_and_a_busy_port_is_one_line_before_the_model_loads(capsys, monkeypatch):
    from binpick.errors import ConfigError

    monkeypatch.delenv("BINPICK_TOKEN", raising=False)
    monkeypatch.delenv("BINPICK_TOKEN_FILE", raising=False)
    with pytest.raises(ConfigError, match="without a token lets anyone on the network plan"):
        ServeConfig(host="0.0.0.0")
    assert ServeConfig(host="0.0.0.0", token="a-token-for-the-network").token
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        code = main(["serve", "--port", str(busy.getsockname()[1]), "--model", "no-such-model"])
    message = capsys.readouterr().err.strip()
    assert code == 2 and "cannot listen on 127.0.0.1" in message and "\n" not in message  # not the model's error


def test_an_unreachable_server_is_one_line(frame_files, capsys):
    code = main(
        [
            "plan",
            "--depth",
            str(frame_files / "depth.png"),
            "--depth-unit",
            "mm",
            "--intrinsics",
            str(frame_files / "intrinsics.json"),
            "--server",
            f"http://127.0.0.1:{_free_port()}",
        ]
    )
    message = capsys.readouterr().err.strip()
    assert code == 2 and "cannot reach" in message and "\n" not in message


def test_a_session_belongs_to_the_client_that_opened_it(frame_files):
    from binpick.serve.schema import OutcomeRequest, PlanRequest
    from binpick.serve.service import UnknownSession

    service = PlanningService(ServeConfig(port=_free_port()), log=lambda message: None)
    service.plan(PlanRequest(**{**request_for(frame_files), "session": "cell-1"}), client="10.0.0.1")
    failed = OutcomeRequest(session="cell-1", rank=0, success=False)
    assert service.outcome(failed, client="10.0.0.1")["failures_since_success"] == 1
    with pytest.raises(UnknownSession, match="session 'cell-1' of this client has no plan"):
        service.outcome(failed, client="10.0.0.2")  # another client cannot report into it
    assert service.outcome(failed, client="10.0.0.1")["failures_since_success"] == 2


def test_a_request_whose_client_went_away_while_it_waited_is_not_planned(frame_files):
    from conftest import patience

    messages = []
    service = PlanningService(ServeConfig(port=_free_port()), log=messages.append)
    server = uvicorn.Server(
        uvicorn.Config(create_app(service), host="127.0.0.1", port=service.config.port, log_level="error")
    )
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    while not server.started:
        time.sleep(0.02)
    body = json.dumps(request_for(frame_files)).encode()
    head = f"POST /plan HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: {len(body)}\r\n\r\n"
    try:
        with service._plan_lock:  # another plan holds the planner
            with socket.create_connection(("127.0.0.1", service.config.port)) as client:
                client.sendall(head.encode() + body)
                time.sleep(0.5)  # the request is read and waits for its turn; then its client leaves
            time.sleep(0.5)
        deadline = time.time() + patience(10)
        while time.time() < deadline and not messages:
            time.sleep(0.05)
        assert messages == ["a request whose client went away while it waited was not planned"]
        assert raw_post(f"http://127.0.0.1:{service.config.port}", "/plan", body, None)[0] == 200
    finally:
        server.should_exit = True
        thread.join(timeout=10)


def test_serve_takes_its_token_from_a_file_and_refuses_a_missing_or_short_one(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("BINPICK_TOKEN", raising=False)
    (tmp_path / "short").write_text("abc\n")
    for path, words in ((tmp_path / "absent", "token file"), (tmp_path / "short", "has 3 characters")):
        code = main(["serve", "--port", str(_free_port()), "--token-file", str(path), "--host", "0.0.0.0"])
        message = capsys.readouterr().err.strip()
        assert code == 2 and words in message and "\n" not in message


def test_an_upload_plans_what_the_json_request_plans_and_is_checked_the_same(server, frame_files):
    from binpick.serve.client import upload_request

    client = PlanClient(server, TOKEN)
    options = dict(color=frame_files / "color.png", pose=frame_files / "pose.json", bin=frame_files / "bin.json")
    request, files = upload_request(frame_files / "depth.png", "mm", frame_files / "intrinsics.json", **options)
    assert request["depth"] == {"format": "png", "data": ""} and set(files) == {"depth", "color"}
    uploaded, sent = client.plan_upload(request, files), client.plan(request_for(frame_files))
    assert [g["T_world_grasp"] for g in uploaded["grasps"]] == [g["T_world_grasp"] for g in sent["grasps"]]
    assert uploaded["grasps"], "the synthetic bin has graspable objects"
    huge = base64.b64decode(_png_header(20000, 20000))
    with pytest.raises(ServiceError, match="400: .*20000x20000 pixels is more than any depth sensor"):
        client.plan_upload(request, {**files, "depth": huge})
    with pytest.raises(ServiceError, match="422: malformed request: depth_unit"):
        client.plan_upload({k: v for k, v in request.items() if k != "depth_unit"}, files)
    with pytest.raises(ServiceError, match="400: depth: sent both as a file and as base64"):
        client.plan_upload({**request, "depth": {"format": "png", "data": "AAAA"}}, files)
    with pytest.raises(ServiceError, match="401"):
        PlanClient(server).plan_upload(request, files)


def test_arrays_in_memory_plan_what_their_files_plan_and_a_wrong_colour_array_is_one_line(server, frame_files):
    from binpick.frame import read_color, read_depth
    from binpick.serve.client import upload_request

    client = PlanClient(server, TOKEN)
    options = dict(color=frame_files / "color.png", pose=frame_files / "pose.json", bin=frame_files / "bin.json")
    request, files = upload_request(frame_files / "depth.png", "mm", frame_files / "intrinsics.json", **options)
    depth, color = read_depth(frame_files / "depth.png"), read_color(frame_files / "color.png")
    assert depth.dtype == np.uint16  # the raw millimetres, as a camera driver holds them
    arrays = dict(pose=request["pose"], bin=request["bin"])
    planned = client.plan_arrays(depth, "mm", request["intrinsics"], color, **arrays)
    uploaded = client.plan_upload(request, files)
    assert planned["grasps"] and planned["grasps"] == uploaded["grasps"]
    with pytest.raises(ServiceError, match=r"400: color: a uint8 array of shape \(.*, 2\), not \(H, W, 3\) uint8 RGB"):
        client.plan_arrays(depth, "mm", request["intrinsics"], color[..., :2], **arrays)


def test_plan_files_uploads_and_falls_back_to_the_json_body_on_a_server_without_uploads(frame_files):
    from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

    seen = []

    class OldServer(BaseHTTPRequestHandler):  # a server before /plan/upload
        def do_POST(self):
            body = self.rfile.read(int(self.headers["Content-Length"]))
            seen.append((self.path, body))
            status, answer = (404, {"detail": "Not Found"}) if self.path == "/plan/upload" else (200, {"grasps": []})
            data = json.dumps(answer).encode()
            self.send_response(status)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(data)))
            self.end_headers()
            self.wfile.write(data)

        def log_message(self, *args):
            pass

    old = ThreadingHTTPServer(("127.0.0.1", 0), OldServer)
    threading.Thread(target=old.serve_forever, daemon=True).start()
    try:
        url = f"http://127.0.0.1:{old.server_address[1]}"
        answer = PlanClient(url).plan_files(frame_files / "depth.png", "mm", frame_files / "intrinsics.json")
    finally:
        old.shutdown()
    assert answer == {"grasps": []} and [path for path, _ in seen] == ["/plan/upload", "/plan"]
    assert json.loads(seen[1][1])["depth"]["data"]  # the fallback carries the image as base64
