"""One headless Chromium for a test module, driven over its DevTools pipe.

Starting Chromium and parsing a run's page (megabytes of JSON) took about a second each time
with ``--dump-dom``, once per state looked at. ``Browser`` opens a page once and moves it on
by its address's fragment (``location.hash``), as a user editing the address does: the page's
own ``hashchange`` listener sets the slider and fires its events. What is read back is the
document as ``--dump-dom`` prints it (``document.documentElement.outerHTML``).

The protocol: JSON messages ending in a NUL byte, commands in on fd 3 and answers out on fd 4
(``--remote-debugging-pipe``).
"""

from __future__ import annotations

import fcntl
import json
import os
import pathlib
import select
import subprocess
import time


class Browser:
    def __init__(self, exe: str):
        cmd_r, self._cmd_w = os.pipe()
        self._resp_r, resp_w = os.pipe()
        # The child's ends go to fds 3 (commands in) and 4 (answers out) by bash's exec, from
        # above fd 9 (clear of 3 and 4; dash takes one-digit descriptors only). No preexec_fn: it
        # is unsafe in a process with threads, as a pytest-xdist worker is.
        cmd_r, resp_w = (_above_9(fd) for fd in (cmd_r, resp_w))
        self.proc = subprocess.Popen(
            ["/bin/bash", "-c", f'exec "$0" "$@" 3<&{cmd_r} 4>&{resp_w} {cmd_r}<&- {resp_w}>&-', exe,
             "--headless=new", "--no-sandbox", "--disable-gpu", "--remote-debugging-pipe", "about:blank"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            pass_fds=(cmd_r, resp_w))
        os.close(cmd_r)
        os.close(resp_w)
        self._buf = b""
        self._events: list[dict] = []
        self._id = 0
        self._session = None
        self._url = None

    def call(self, method: str, timeout: float = 120.0, **params):
        """Send one command and return its result (events and other answers are passed over)."""
        self._id += 1
        msg = {"id": self._id, "method": method, "params": params}
        if self._session is not None and not method.startswith(("Target.", "Browser.")):
            msg["sessionId"] = self._session
        os.write(self._cmd_w, json.dumps(msg).encode() + b"\0")
        m = self._next(lambda m: m.get("id") == self._id, method, timeout)
        if "error" in m:
            raise RuntimeError(f"{method}: {m['error']}")
        return m["result"]

    def _next(self, wanted, what: str, timeout: float) -> dict:
        """The first message ``wanted`` accepts (events come in between: those kept in
        ``self._events`` until looked for)."""
        for k, m in enumerate(self._events):
            if wanted(m):
                return self._events.pop(k)
        end = time.monotonic() + timeout
        while True:
            while b"\0" in self._buf:
                raw, self._buf = self._buf.split(b"\0", 1)
                m = json.loads(raw)
                if wanted(m):
                    return m
                if "method" in m:
                    self._events.append(m)
            left = end - time.monotonic()
            if left <= 0 or not select.select([self._resp_r], [], [], left)[0]:
                raise TimeoutError(f"Chromium did not answer {what} in {timeout} s")
            chunk = os.read(self._resp_r, 1 << 20)
            if not chunk:
                raise RuntimeError("Chromium closed its pipe")
            self._buf += chunk

    def evaluate(self, expression: str):
        """The value of a JavaScript expression in the page (a promise is awaited)."""
        r = self.call("Runtime.evaluate", expression=expression, awaitPromise=True, returnByValue=True)
        if "exceptionDetails" in r:
            raise RuntimeError(f"{expression[:80]}: {r['exceptionDetails']}")
        return r["result"].get("value")

    def show(self, page: pathlib.Path, fragment: str, fresh: bool = False) -> str:
        """The document of ``page`` at address fragment ``fragment``. The page is loaded when it
        is not the one shown, or when ``fresh`` (as a new window would show it); otherwise only
        its fragment is changed."""
        url = page.resolve().as_uri()
        if self._session is None:
            tid = self.call("Target.createTarget", url="about:blank")["targetId"]
            self._session = self.call("Target.attachToTarget", targetId=tid, flatten=True)["sessionId"]
            self.call("Page.enable")
        if fresh and url == self._url:  # the same document with another fragment would not load again
            self._load("about:blank", "a blank page")
            self._url = None
        if url != self._url:
            self._load(f"{url}#{fragment}", page.name)
            self._url = url
        else:
            # the page's own listener runs first (it was added first); this one then hands back
            self.evaluate(
                f"new Promise(r => {{ const h = {json.dumps('#' + fragment)}; if (location.hash === h) return r(1);"
                " addEventListener('hashchange', () => r(1), {once: true}); location.hash = h; })")
        return self.evaluate("document.documentElement.outerHTML")

    def _load(self, url: str, what: str) -> None:
        self._events.clear()
        self.call("Page.navigate", url=url)
        self._next(lambda m: m.get("method") == "Page.loadEventFired", f"the load of {what}", 120.0)

    def close(self) -> None:
        try:
            self.call("Browser.close", timeout=10)
        except (OSError, RuntimeError, TimeoutError):
            pass
        os.close(self._cmd_w)
        os.close(self._resp_r)
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


def _above_9(fd: int) -> int:
    """``fd`` moved to a descriptor number of 10 or more (the old one closed)."""
    new = fcntl.fcntl(fd, fcntl.F_DUPFD_CLOEXEC, 10)
    os.close(fd)
    return new
