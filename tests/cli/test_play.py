"""``synth play``'s server and session: the page's files and nothing else, moves as rounds of the
game, malformed messages answered with errors, clients that vanish, and the command line."""

from __future__ import annotations

import http.client
import json
import socket
import subprocess
import sys
import threading

import numpy as np
import pytest
from support import SPECS

from synth.cli.common import load
from synth.cli.simulate import make_controller
from synth.play.server import PlayServer
from synth.play.session import IllegalMove, PlaySession
from synth.solve.explicit import solve_problem

SPEC = SPECS / "city_blocks.surv"


@pytest.fixture(scope="module")
def session():
    import argparse

    problem = load(argparse.Namespace(spec=str(SPEC), map=None))
    sol = solve_problem(problem)
    return PlaySession(problem.game, sol, problem.grid,
                       lambda: make_controller(problem, sol, planner="receding", gain="exact",
                                               baseline=False)[0],
                       K=problem.patrol_window, seed=0, visibility=problem.visibility,
                       title="city")


@pytest.fixture()
def server(session):
    session.reset()
    srv = PlayServer(session, "127.0.0.1", 0)
    thread = threading.Thread(target=srv.serve_forever, kwargs={"poll_interval": 0.05},
                              daemon=True)
    thread.start()
    yield srv
    srv.shutdown()
    srv.server_close()


def request(srv, method: str, path: str, body: bytes | None = None, headers=None):
    host, port = srv.server_address[:2]
    conn = http.client.HTTPConnection(host, port, timeout=10)
    conn.request(method, path, body=body, headers=headers or {})
    res = conn.getresponse()
    data = res.read()
    conn.close()
    return res.status, res.getheader("Content-Type"), data


def post(srv, path: str, obj) -> tuple[int, dict]:
    body = obj if isinstance(obj, bytes) else json.dumps(obj).encode()
    status, _, data = request(srv, "POST", path, body, {"Content-Type": "application/json"})
    return status, json.loads(data)


def test_serves_the_page_and_only_its_own_files(server):
    status, kind, body = request(server, "GET", "/")
    assert status == 200 and kind.startswith("text/html") and b"play.js" in body
    for name, kind_prefix in (("play.js", "text/javascript"), ("play.css", "text/css")):
        status, kind, _ = request(server, "GET", f"/static/{name}")
        assert status == 200 and kind.startswith(kind_prefix), kind
    for path in ("/static/../session.py", "/static/%2e%2e/server.py", "/../../etc/passwd",
                 "/static/", "/static/play.js/..", "//etc/passwd", "/static/.hidden",
                 "/synth/play/server.py", "/api/nothing"):
        status, kind, body = request(server, "GET", path)
        assert status == 404 and kind == "application/json", path
        assert b"root:" not in body and b"import" not in body


def test_a_move_is_one_round_of_the_game(server, session):
    status, _, data = request(server, "GET", "/api/state")
    state = json.loads(data)
    assert status == 200 and state["step"] == 0
    for key in ("agent", "target_location", "belief", "sees", "winning", "reach", "plan",
                "receding", "escaped", "in_w", "guard_violations", "legal"):
        assert key in state
    legal = state["legal"]
    assert "stay" in legal
    status, after = post(server, "/api/move", {"move": legal[0]})
    assert status == 200 and after["step"] == 1 and len(after["receding"]) == 2
    assert after["in_w"] and not after["escaped"] and after["guard_violations"] == 0
    ep = session.episode
    assert after["step"] == ep.steps
    assert ep.shield.contains(ep.agent, ep.value)
    # what the page is told matches the game: the agent's view, W's column, the knowledge
    h, w = session.vantage_map.shape
    import base64

    sees = np.unpackbits(np.frombuffer(base64.b64decode(after["sees"]), dtype=np.uint8),
                         count=h * w).reshape(h, w).astype(bool)
    assert np.array_equal(sees, ep.views.visible(ep.agent))
    coords = session.game.arena.coords
    assert sorted(map(tuple, after["winning"])) == sorted(
        tuple(coords[x]) for x in np.flatnonzero(session.solution.winning[:, ep.value]))
    # a reload reads the same state
    _, _, again = request(server, "GET", "/api/state")
    assert json.loads(again) == after


def test_malformed_messages_are_errors_not_crashes(server):
    bad = [b"not json", b"[1, 2]", b'{"move": 3}', b'{"move": "north"}', b'{"moves": "up"}',
           b'\xff\xfe', json.dumps({"move": "up", "extra": 1}).encode()]
    for body in bad:
        status, reply = post(server, "/api/move", body)
        assert status == 400 and "error" in reply, body
    status, reply = post(server, "/api/reset", {"again": True})
    assert status == 400
    status, _, data = request(server, "POST", "/api/move", b"x" * 5000,
                              {"Content-Length": "5000"})
    assert status == 400 and b"over" in data
    status, _, _ = request(server, "DELETE", "/api/state")
    assert status == 405
    status, _, data = request(server, "GET", "/api/state")  # still serving, game untouched
    assert status == 200 and json.loads(data)["step"] == 0


def test_an_illegal_move_is_refused_and_the_game_waits(server, session):
    state = session.state()
    blocked = [d for d in ("up", "down", "left", "right") if d not in state["legal"]]
    assert blocked, "the spec's start should have a wall or an edge next to the target"
    status, reply = post(server, "/api/move", {"move": blocked[0]})
    assert status == 409 and "cannot move" in reply["error"]
    assert reply["state"]["step"] == state["step"] and reply["state"]["refused"] == 1
    with pytest.raises(IllegalMove):
        session.move(blocked[0])
    with pytest.raises(KeyError):
        session.move("sideways")


def test_a_client_that_vanishes_mid_request_does_not_stop_the_server(server):
    host, port = server.server_address[:2]
    for partial in (b"POST /api/move HTTP/1.1\r\nContent-Length: 100\r\n\r\n{\"mo",
                    b"GET /api/sta"):
        s = socket.create_connection((host, port), timeout=5)
        s.sendall(partial)
        s.close()
    status, reply = post(server, "/api/move", {"move": "stay"})
    assert status == 200 and reply["step"] == 1


def test_reset_starts_a_new_game(server):
    post(server, "/api/move", {"move": "stay"})
    status, reply = post(server, "/api/reset", {})
    assert status == 200 and reply["step"] == 0 and reply["game"] >= 2


def test_play_command_binds_localhost():
    proc = subprocess.Popen([sys.executable, "-m", "synth", "play", str(SPEC), "--port", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        assert line.startswith("synth play: http://127.0.0.1:"), line
    finally:
        proc.terminate()
        proc.wait(10)


def test_play_command_rejects_bad_input(tmp_path, capsys):
    from synth.cli import main

    def play(*args: str) -> tuple[int, str]:
        try:
            code = main(["play", *args])
        except SystemExit as exc:  # argparse's usage errors
            code = int(exc.code)
        err = capsys.readouterr().err  # progress lines, then the one error line
        return code, "\n".join(line for line in err.splitlines()
                               if not line.startswith(("building the game", "solving (")))

    code, err = play(str(SPEC), "--port", "70000")
    assert code == 2 and "--port" in err and "Traceback" not in err
    code, err = play(str(tmp_path / "nope.surv"))
    assert code == 2 and "nope.surv" in err and len(err.strip().splitlines()) == 1
    with socket.socket() as taken:  # a port in use: one line, exit 2
        taken.bind(("127.0.0.1", 0))
        taken.listen(1)
        code, err = play(str(SPEC), "--port", str(taken.getsockname()[1]))
    assert code == 2 and "cannot listen" in err and len(err.strip().splitlines()) == 1


def test_cut_bodies_deep_json_and_head(server, session):
    """A body shorter than its Content-Length (the client closed) is refused, not played as
    a move; a 2,000-deep JSON array is a 400, not a 500; HEAD answers like GET without a
    body; PUT says which methods there are."""
    host, port = server.server_address[:2]
    step = session.state()["step"]
    s = socket.create_connection((host, port), timeout=5)
    s.sendall(b'POST /api/move HTTP/1.1\r\nContent-Length: 100\r\n\r\n{"move": "stay"}')
    s.shutdown(socket.SHUT_WR)
    reply = b""
    while chunk := s.recv(4096):  # the whole answer: the server closes after an error
        reply += chunk
    s.close()
    assert b" 400 " in reply.split(b"\r\n", 1)[0] and b"cut" in reply
    assert session.state()["step"] == step  # nothing was played
    status, reply = post(server, "/api/move", b"[" * 2000 + b"]" * 2000)
    assert status == 400 and "nested" in reply["error"]
    status, kind, data = request(server, "HEAD", "/api/state")
    assert status == 200 and kind == "application/json" and data == b""
    status, _, _ = request(server, "HEAD", "/nope")
    assert status == 404
    conn = http.client.HTTPConnection(host, port, timeout=10)
    conn.request("PUT", "/api/state")
    res = conn.getresponse()
    res.read()
    assert res.status == 405 and res.getheader("Allow") == "GET, HEAD, POST"
    conn.close()


def test_ipv6_and_an_empty_host(session, tmp_path, capsys):
    """``--host ::1`` binds IPv6 (where the machine has it); ``--host ''`` is refused before
    anything is built."""
    from synth.cli import main

    try:
        srv = PlayServer(session, "::1", 0)
    except OSError:
        pytest.skip("no IPv6 loopback on this machine")
    assert srv.url.startswith("http://[::1]:")
    srv.server_close()
    assert main(["play", str(SPEC), "--host", ""]) == 2
    err = capsys.readouterr().err
    assert "--host: an empty address" in err and "building the game" not in err


def test_the_page_gets_the_sensors_and_the_team_view(tmp_path):
    """With a camera and an alarm the page's map lists them and its "sees" holds what they
    watch besides the agent's own view."""
    import argparse
    import base64

    from synth.model.visibility import watched_cells

    text = SPEC.read_text().replace('"maps/', f'"{SPECS}/maps/').replace(
        "always belief", "camera at (20, 20) range 6\nalarm at (31, 27)\nalways belief", 1)
    spec = tmp_path / "cam.surv"
    spec.write_text(text)
    problem = load(argparse.Namespace(spec=str(spec), map=None))
    sol = solve_problem(problem)
    s = PlaySession(problem.game, sol, problem.grid,
                    lambda: make_controller(problem, sol, planner="receding", gain="exact",
                                            baseline=False)[0],
                    K=problem.patrol_window, seed=0, visibility=problem.visibility, title="c")
    info = s.map_info()
    assert info["cameras"] == [[20, 20]] and info["alarms"] == [[31, 27]]
    n = problem.grid.free.size
    sees = np.unpackbits(np.frombuffer(base64.b64decode(s.state()["sees"]), np.uint8),
                         count=n).astype(bool).reshape(problem.grid.shape)
    watched = watched_cells(problem.grid.free, problem.visibility)
    assert watched[31, 27] and watched.sum() > 1 and (sees >= watched).all()
