"""``synth play`` in a real browser: Debian's headless Chromium (installed by the Makefile), driven
over the Chrome DevTools protocol on a pipe (``--remote-debugging-pipe``: messages are JSON
objects ended by a NUL byte on file descriptors 3 and 4), with nothing but the standard library.

The script opens the page, presses arrow keys, checks the game's state on the page and on the
server, reloads the page and closes the tab mid-game (the game goes on), and checks a screenshot:
the map is drawn, with the agent, the target and what the agent sees in their colours."""

from __future__ import annotations

import base64
import io
import json
import os
import re
import select
import shutil
import subprocess
import sys
import tempfile
import time
import urllib.request

import numpy as np
import pytest
from PIL import Image
from support import SPECS

CHROMIUM = next((p for p in ("/usr/lib/chromium/chromium", shutil.which("chromium") or "")
                 if p and os.path.exists(p)), None)
KEYS = {"ArrowUp": 38, "ArrowDown": 40, "ArrowLeft": 37, "ArrowRight": 39, " ": 32}


class Browser:
    """A headless Chromium and the DevTools protocol over its pipe."""

    def __init__(self, profile: str, timeout: float = 30.0) -> None:
        ours_r, theirs_w = os.pipe()  # Chromium writes fd 4, we read
        theirs_r, ours_w = os.pipe()  # we write, Chromium reads fd 3

        def fds() -> None:  # dup first: dup2 onto itself would keep close-on-exec
            a, b = os.dup(theirs_r), os.dup(theirs_w)
            os.dup2(a, 3)
            os.dup2(b, 4)

        self.proc = subprocess.Popen(
            [CHROMIUM, "--headless=new", "--no-sandbox", "--disable-gpu",
             "--disable-dev-shm-usage", "--no-first-run", "--no-default-browser-check",
             "--disable-extensions", "--disable-background-networking",
             "--remote-debugging-pipe", f"--user-data-dir={profile}",
             "--window-size=1280,900", "about:blank"],
            preexec_fn=fds, close_fds=False, stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        os.close(theirs_r)
        os.close(theirs_w)
        self.rfd, self.wfd = ours_r, ours_w
        self.timeout = timeout
        self.buf = b""
        self.next_id = 0
        self.events: list[dict] = []

    def call(self, method: str, params: dict | None = None, session: str | None = None) -> dict:
        self.next_id += 1
        msg = {"id": self.next_id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self.wfd, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + self.timeout
        while True:
            while b"\0" in self.buf:
                raw, self.buf = self.buf.split(b"\0", 1)
                reply = json.loads(raw)
                if reply.get("id") == self.next_id:
                    if "error" in reply:
                        raise RuntimeError(f"{method}: {reply['error']}")
                    return reply.get("result", {})
                self.events.append(reply)
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([self.rfd], [], [], left)[0]:
                raise TimeoutError(f"no answer to {method}")
            chunk = os.read(self.rfd, 1 << 20)
            if not chunk:
                raise EOFError("Chromium closed the pipe")
            self.buf += chunk

    def open(self, url: str) -> str:
        """A new tab at ``url``; returns its session id."""
        target = self.call("Target.createTarget", {"url": "about:blank"})["targetId"]
        session = self.call("Target.attachToTarget", {"targetId": target, "flatten": True}
                            )["sessionId"]
        self.call("Page.enable", session=session)
        self.call("Page.navigate", {"url": url}, session=session)
        self.tabs = getattr(self, "tabs", {})
        self.tabs[session] = target
        return session

    def close_tab(self, session: str) -> None:
        self.call("Target.closeTarget", {"targetId": self.tabs.pop(session)})

    def js(self, session: str, expr: str):
        out = self.call("Runtime.evaluate", {"expression": expr, "returnByValue": True},
                        session=session)
        return out.get("result", {}).get("value")

    def wait(self, session: str, expr: str, timeout: float = 20.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            value = self.js(session, expr)
            if value:
                return value
            time.sleep(0.05)
        raise TimeoutError(f"the page never made {expr!r} true")

    def key(self, session: str, key: str) -> None:
        code = key if key != " " else "Space"
        for kind in ("keyDown", "keyUp"):
            self.call("Input.dispatchKeyEvent", {"type": kind, "key": key, "code": code,
                                                 "windowsVirtualKeyCode": KEYS[key]},
                      session=session)

    def screenshot(self, session: str) -> Image.Image:
        data = self.call("Page.captureScreenshot", {"format": "png"}, session=session)["data"]
        return Image.open(io.BytesIO(base64.b64decode(data))).convert("RGB")

    def close(self) -> None:
        try:
            self.call("Browser.close")
            self.proc.wait(10)
        except Exception:
            self.proc.kill()
            self.proc.wait(10)
        os.close(self.rfd)
        os.close(self.wfd)


@pytest.fixture(scope="module")
def server():
    """``synth play`` on the shipped city spec, on a free port of 127.0.0.1."""
    proc = subprocess.Popen([sys.executable, "-m", "synth", "play",
                             str(SPECS / "city_blocks.surv"), "--port", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = proc.stdout.readline()
    m = re.search(r"http://127\.0\.0\.1:\d+/", line)
    assert m, (line, proc.stderr.read() if proc.poll() is not None else "")
    yield m.group(0)
    proc.terminate()
    proc.wait(10)


def server_state(url: str) -> dict:
    with urllib.request.urlopen(url + "api/state", timeout=10) as res:
        return json.loads(res.read())


@pytest.fixture()
def browser():
    assert CHROMIUM, "Chromium is missing: `make system-deps` installs Debian's chromium"
    with tempfile.TemporaryDirectory() as profile:
        b = Browser(profile)
        try:
            yield b
        finally:
            b.close()


def colour_share(img: Image.Image, rgb: tuple[int, int, int], tol: int = 12) -> float:
    a = np.asarray(img).astype(int)
    return float((np.abs(a - np.array(rgb)).max(axis=2) <= tol).mean())


def test_a_person_plays_the_target_in_the_browser(server, browser, tmp_path):
    tab = browser.open(server)
    browser.wait(tab, "window.playReady === true")
    start = browser.js(tab, "window.playState.step")
    before = server_state(server)
    assert before["step"] == start
    legal = before["legal"]
    presses = [k for k, d in (("ArrowRight", "right"), ("ArrowDown", "down"),
                              ("ArrowLeft", "left"), ("ArrowUp", "up")) if d in legal][:1]
    presses += [" ", " "]
    for i, key in enumerate(presses, start=1):
        browser.key(tab, key)
        browser.wait(tab, f"window.playState.step === {start + i}")
    state = server_state(server)
    page = browser.js(tab, "JSON.stringify(window.playState)")
    assert json.loads(page)["step"] == state["step"] == start + len(presses)
    assert state["guard_violations"] == 0 and state["in_w"] and not state["escaped"]
    assert len(state["receding"]) == state["step"] + 1
    status = browser.js(tab, "document.getElementById('status').textContent")
    assert f"step {state['step']}" in status

    img = browser.screenshot(tab)
    img.save(tmp_path / "play.png")
    assert img.size[0] >= 800 and img.size[1] >= 600
    assert colour_share(img, (0, 114, 189), tol=30) > 0        # the agent
    assert colour_share(img, (214, 39, 40), tol=30) > 0        # the target
    assert colour_share(img, (255, 226, 138), tol=20) > 0.005  # what the agent sees
    assert colour_share(img, (43, 43, 43), tol=10) > 0.005     # the buildings
    assert not browser.js(tab, "document.getElementById('escaped').hidden === false")

    # a reload mid-game picks the game up where it was
    browser.call("Page.reload", session=tab)
    browser.wait(tab, f"window.playReady === true && window.playState.step === {state['step']}")
    # a closed tab too: the next tab finds the same game and plays on
    browser.close_tab(tab)
    tab = browser.open(server)
    browser.wait(tab, f"window.playReady === true && window.playState.step === {state['step']}")
    browser.key(tab, " ")
    browser.wait(tab, f"window.playState.step === {state['step'] + 1}")
    assert server_state(server)["step"] == state["step"] + 1

    # a wall: the move is refused with a message, the game does not advance
    here = server_state(server)
    blocked = [k for k, d in (("ArrowRight", "right"), ("ArrowDown", "down"),
                              ("ArrowLeft", "left"), ("ArrowUp", "up")) if d not in here["legal"]]
    if blocked:
        browser.key(tab, blocked[0])
        browser.wait(tab, "document.getElementById('message').textContent.length > 0")
        assert server_state(server)["step"] == here["step"]


def test_the_page_shows_an_escape_clearly(server, browser):
    """The escape banner is the page's own: forced on a drawn state, it shows and the board's
    border turns red (the guard keeps real games from ever showing it)."""
    tab = browser.open(server)
    browser.wait(tab, "window.playReady === true")
    browser.js(tab, "show(Object.assign({}, window.playState, {escaped: true}))")
    assert browser.js(tab, "document.getElementById('escaped').hidden") is False
    img = browser.screenshot(tab)
    assert colour_share(img, (214, 39, 40), tol=20) > 0.01
