"""The HTML report as a person sees it: opened in headless Chromium.

The canonical car's report is built into a temporary directory and
``index.html`` is loaded from disk in headless Chromium, driven over the
Chrome DevTools protocol by the small standard-library WebSocket client
below (no extra Python package).  The test checks that every image loaded
and decoded (naturalWidth > 0), that the page logged no console error and
threw no exception, that the tables are there (the modal table row by row),
and keeps a full-page screenshot (``report.png`` in the pytest temporary
directory; also copied into ``$HISRIDE_SCREENSHOT_DIR`` when that is set).

Chromium is not a Python dependency: without it (``apt-get install
chromium`` on Debian/Ubuntu) the tests are skipped.  ``HISRIDE_CHROMIUM``
names another executable (Chrome, Chromium) to use.
"""
import base64
import json
import os
import shutil
import socket
import struct
import subprocess
import time
import urllib.request
from pathlib import Path
from urllib.parse import urlsplit

import pytest

import hisride
from hisride.report import build_report

BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
MODES = ("bounce", "roll", "hop_bounce", "hop_roll")
VEHICLES = {"his": "HIS", "equivalent_bounce": "equivalent bounce",
            "equivalent_roll": "equivalent roll"}
TIMEOUT = 30.0


def find_browser():
    """The Chromium executable: $HISRIDE_CHROMIUM, else the first on PATH."""
    env = os.environ.get("HISRIDE_CHROMIUM")
    if env:
        return shutil.which(env) or (env if os.access(env, os.X_OK) else None)
    for name in BROWSERS:
        path = shutil.which(name)
        if path:
            return path
    return None


# --------------------------------------------------------------------------
# A minimal WebSocket client (RFC 6455): text frames out (masked), text
# frames in (fragments joined), ping answered.  Enough for the DevTools
# protocol on localhost.

class WebSocket:
    def __init__(self, url: str, timeout: float = TIMEOUT):
        u = urlsplit(url)
        self.sock = socket.create_connection((u.hostname, u.port), timeout=timeout)
        key = base64.b64encode(os.urandom(16)).decode("ascii")
        self.sock.sendall((f"GET {u.path} HTTP/1.1\r\nHost: {u.hostname}:{u.port}\r\n"
                           "Upgrade: websocket\r\nConnection: Upgrade\r\n"
                           f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n")
                          .encode("ascii"))
        head = b""
        while b"\r\n\r\n" not in head:
            chunk = self.sock.recv(4096)
            if not chunk:
                raise ConnectionError("DevTools closed the connection during the handshake")
            head += chunk
        head, self.buf = head.split(b"\r\n\r\n", 1)
        status = head.split(b"\r\n", 1)[0]
        if b" 101 " not in status + b" ":
            raise ConnectionError(f"WebSocket handshake refused: {status!r}")

    def _read(self, n: int) -> bytes:
        while len(self.buf) < n:
            chunk = self.sock.recv(max(65536, n - len(self.buf)))
            if not chunk:
                raise ConnectionError("DevTools closed the connection")
            self.buf += chunk
        out, self.buf = self.buf[:n], self.buf[n:]
        return out

    def _frame(self, opcode: int, payload: bytes) -> None:
        n = len(payload)
        head = bytes([0x80 | opcode])
        if n < 126:
            head += bytes([0x80 | n])
        elif n < 1 << 16:
            head += bytes([0x80 | 126]) + struct.pack("!H", n)
        else:
            head += bytes([0x80 | 127]) + struct.pack("!Q", n)
        mask = os.urandom(4)
        body = bytes(b ^ mask[i % 4] for i, b in enumerate(payload))
        self.sock.sendall(head + mask + body)

    def send(self, text: str) -> None:
        self._frame(0x1, text.encode("utf-8"))

    def recv(self) -> str:
        parts = []
        while True:
            b0, b1 = self._read(2)
            opcode, n = b0 & 0x0F, b1 & 0x7F
            if n == 126:
                n = struct.unpack("!H", self._read(2))[0]
            elif n == 127:
                n = struct.unpack("!Q", self._read(8))[0]
            mask = self._read(4) if b1 & 0x80 else None
            data = self._read(n)
            if mask:
                data = bytes(b ^ mask[i % 4] for i, b in enumerate(data))
            if opcode == 0x8:
                raise ConnectionError("DevTools closed the WebSocket")
            if opcode == 0x9:
                self._frame(0xA, data)
                continue
            if opcode in (0x0, 0x1, 0x2):
                parts.append(data)
                if b0 & 0x80:
                    return b"".join(parts).decode("utf-8")

    def close(self) -> None:
        try:
            self._frame(0x8, b"")
        except OSError:
            pass
        self.sock.close()


class Page:
    """One browser tab over the DevTools protocol; keeps every event it sees."""

    def __init__(self, ws_url: str):
        self.ws = WebSocket(ws_url)
        self.next_id = 0
        self.events = []

    def call(self, method: str, **params):
        self.next_id += 1
        my_id = self.next_id
        self.ws.send(json.dumps({"id": my_id, "method": method, "params": params}))
        deadline = time.monotonic() + TIMEOUT
        while time.monotonic() < deadline:
            msg = json.loads(self.ws.recv())
            if msg.get("id") == my_id:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg.get("result", {})
            if "method" in msg:
                self.events.append(msg)
        raise TimeoutError(method)

    def wait_event(self, method: str, since: int = 0):
        for e in self.events[since:]:
            if e["method"] == method:
                return e
        deadline = time.monotonic() + TIMEOUT
        while time.monotonic() < deadline:
            msg = json.loads(self.ws.recv())
            if "method" in msg:
                self.events.append(msg)
                if msg["method"] == method:
                    return msg
        raise TimeoutError(method)

    def evaluate(self, expression: str):
        r = self.call("Runtime.evaluate", expression=expression, returnByValue=True,
                      awaitPromise=True)
        if "exceptionDetails" in r:
            raise RuntimeError(f"{expression!r}: {r['exceptionDetails']}")
        return r["result"].get("value")

    def open(self, url: str) -> None:
        """Navigate and wait for the load event; then let the page settle."""
        since = len(self.events)
        self.call("Page.navigate", url=url)
        self.wait_event("Page.loadEventFired", since)
        self.evaluate("new Promise(r => requestAnimationFrame(() => setTimeout(r, 100)))")
        self.loaded_at = since

    def errors(self, since: int = 0) -> list:
        """Console errors, uncaught exceptions and browser log errors, as text."""
        out = []
        for e in self.events[since:]:
            p = e.get("params", {})
            if e["method"] == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
                out.append("console." + p["type"] + ": " + " ".join(
                    str(a.get("value", a.get("description", ""))) for a in p.get("args", [])))
            elif e["method"] == "Runtime.exceptionThrown":
                d = p.get("exceptionDetails", {})
                out.append("exception: " + d.get("exception", {}).get("description", d.get("text", "")))
            elif e["method"] == "Log.entryAdded" and p.get("entry", {}).get("level") == "error":
                out.append(f"log ({p['entry'].get('source')}): {p['entry'].get('text')} "
                           f"{p['entry'].get('url', '')}".rstrip())
        return out

    def screenshot(self, path: Path) -> Path:
        size = self.call("Page.getLayoutMetrics")["cssContentSize"]
        shot = self.call("Page.captureScreenshot", format="png", captureBeyondViewport=True,
                         clip={"x": 0, "y": 0, "width": size["width"],
                               "height": size["height"], "scale": 1})
        path.write_bytes(base64.b64decode(shot["data"]))
        return path

    def close(self) -> None:
        self.ws.close()


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    exe = find_browser()
    if exe is None and os.environ.get("HISRIDE_CHROMIUM"):
        pytest.skip(f"HISRIDE_CHROMIUM={os.environ['HISRIDE_CHROMIUM']!r} is not an executable: "
                    "the report is not checked in a browser")
    if exe is None:
        pytest.skip("Chromium not found (install it, e.g. `apt-get install chromium`, or set "
                    "HISRIDE_CHROMIUM): the report is not checked in a browser")
    profile = tmp_path_factory.mktemp("chromium-profile")
    log = open(profile.parent / "chromium.log", "wb")
    proc = subprocess.Popen(
        [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--disable-extensions", "--no-first-run", "--no-default-browser-check",
         "--mute-audio", "--hide-scrollbars", "--window-size=1280,900",
         f"--user-data-dir={profile}", "--remote-debugging-port=0", "about:blank"],
        stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT)
    try:
        port_file = profile / "DevToolsActivePort"
        deadline = time.monotonic() + TIMEOUT
        while not (port_file.exists() and port_file.read_text().count("\n") >= 1):
            if proc.poll() is not None or time.monotonic() > deadline:
                log.flush()
                raise RuntimeError(f"{exe} did not start its DevTools server:\n"
                                   + (profile.parent / "chromium.log").read_text(errors="replace")[-2000:])
            time.sleep(0.05)
        port = int(port_file.read_text().split()[0])
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=TIMEOUT) as r:
            targets = json.load(r)
        page = Page(next(t["webSocketDebuggerUrl"] for t in targets if t["type"] == "page"))
        for domain in ("Page", "Runtime", "Log"):
            page.call(f"{domain}.enable")
        yield page
        page.close()
    finally:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        log.close()


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    return build_report(hisride.typical(), tmp_path_factory.mktemp("browser") / "hisride-report",
                        quiet=True)


@pytest.fixture(scope="module")
def shown(browser, report, tmp_path_factory):
    """The report loaded in the browser: what the page holds after load."""
    browser.open((report.out / "index.html").resolve().as_uri())
    page = browser.evaluate("""(() => ({
        title: document.title,
        h1: document.querySelector('h1') && document.querySelector('h1').innerText,
        images: Array.from(document.images).map(i => ({
            alt: i.alt, complete: i.complete, width: i.naturalWidth, height: i.naturalHeight,
            shown: i.getBoundingClientRect().width})),
        tables: Array.from(document.querySelectorAll('table')).map(t => ({
            heading: (() => { let e = t.previousElementSibling;
                              while (e && !/^H[1-6]$/.test(e.tagName)) e = e.previousElementSibling;
                              return e ? e.innerText : null; })(),
            visible: t.getBoundingClientRect().height > 0,
            rows: Array.from(t.rows).map(r => Array.from(r.cells).map(c => c.innerText.trim()))}))
    }))()""")
    page["errors"] = browser.errors(browser.loaded_at)
    page["screenshot"] = browser.screenshot(tmp_path_factory.mktemp("screenshot") / "report.png")
    return page


def test_every_image_loaded(shown, report):
    figures = report.results["figures"]
    assert len(shown["images"]) == len(figures) >= 6
    bad = [i for i in shown["images"] if not (i["complete"] and i["width"] > 0 and i["height"] > 0)]
    assert not bad, f"images that did not load: {bad}"
    assert all(i["shown"] > 0 for i in shown["images"])


def test_no_console_errors(shown):
    assert shown["errors"] == []


def test_tables_present(shown, report):
    assert shown["title"] == f"hisride report: {report.results['vehicle']}"
    assert shown["h1"] == shown["title"]
    tables = {t["heading"]: t for t in shown["tables"]}
    assert len(shown["tables"]) > 0
    assert {"Vehicle parameters", "Derived quantities", "Modes", "Equivalent conventional cars",
            "RMS ride indices", "Exact model vs LTI model"} <= set(tables)
    assert all(t["visible"] and len(t["rows"]) > 1 for t in shown["tables"])
    rms = tables["RMS ride indices"]["rows"]
    assert len(rms) == 1 + len(report.results["speeds_m_s"]) * 8 * 3


def test_modal_table_rows(shown, report):
    """The modal table shows every vehicle's four modes, as computed."""
    rows = next(t["rows"] for t in shown["tables"] if t["heading"] == "Modes")
    assert rows[0] == ["vehicle", "mode", "f_n exact [Hz]", "zeta exact", "f_n LTI [Hz]",
                       "zeta LTI"]
    exact, ss = report.results["modes"]["exact"], report.results["modes"]["ss"]
    expected = []
    for name, label in VEHICLES.items():
        ex = exact[name] if name == "his" else exact[name]["modes"]
        lt = ss[name] if name == "his" else ss[name]["modes"]
        for m in MODES:
            expected.append([label, m, f"{ex[m]['f_hz']:.4f}", f"{ex[m]['zeta']:.4f}",
                             f"{lt[m]['f_hz']:.4f}", f"{lt[m]['zeta']:.4f}"])
    assert rows[1:] == expected
    # as the README states them: bounce 1.112 Hz, roll 2.055 Hz on the HIS car
    assert rows[1][2].startswith("1.11") and rows[2][2].startswith("2.05")


@pytest.fixture(scope="module")
def car_report(tmp_path_factory):
    from hisride.report_car import build_car_report
    return build_car_report(hisride.preset("full_car_roll_his"),
                            tmp_path_factory.mktemp("browser-car") / "hisride-report", quiet=True)


def _load(browser, report):
    browser.open((report.out / "index.html").resolve().as_uri())
    page = browser.evaluate("""(() => ({
        title: document.title,
        images: Array.from(document.images).map(i => ({
            complete: i.complete, width: i.naturalWidth, shown: i.getBoundingClientRect().width})),
        tables: Array.from(document.querySelectorAll('table')).map(t => ({
            heading: (() => { let e = t.previousElementSibling;
                              while (e && !/^H[1-6]$/.test(e.tagName)) e = e.previousElementSibling;
                              return e ? e.innerText : null; })(),
            rows: t.rows.length}))
    }))()""")
    page["errors"] = browser.errors(browser.loaded_at)
    return page


def test_full_car_report_in_the_browser(browser, car_report):
    page = _load(browser, car_report)
    assert page["title"] == "hisride report: full_car_roll_his"
    assert len(page["images"]) == len(car_report.results["figures"]) >= 9
    assert all(i["complete"] and i["width"] > 0 and i["shown"] > 0 for i in page["images"])
    assert page["errors"] == []
    headings = {t["heading"] for t in page["tables"]}
    assert {"Modes (exact roots of det D(s))", "Stiffness"} <= headings
    assert any(h and h.startswith("Ride") for h in headings)
    assert all(t["rows"] > 1 for t in page["tables"])


def test_screenshot(shown):
    path = shown["screenshot"]
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = struct.unpack("!II", data[16:24])
    assert width >= 800 and height > 2000 and len(data) > 50_000
    target = os.environ.get("HISRIDE_SCREENSHOT_DIR")
    if target:
        Path(target).mkdir(parents=True, exist_ok=True)
        shutil.copy(path, Path(target) / "report.png")


def test_harness_sees_broken_pages(browser, tmp_path):
    """The checks above can fail: a broken image and a console error are seen."""
    bad = tmp_path / "bad.html"
    bad.write_text("<!DOCTYPE html><html><body><img src='missing.png'>"
                   "<script>console.error('boom')</script></body></html>")
    browser.open(bad.as_uri())
    widths = browser.evaluate("Array.from(document.images).map(i => i.naturalWidth)")
    errors = browser.errors(browser.loaded_at)
    assert widths == [0]
    assert any("boom" in e for e in errors) and any("missing.png" in e for e in errors), errors
