"""The plan report (NAME.html) in a real browser: headless Chromium, driven over the DevTools
protocol through --remote-debugging-pipe (fd 3 in, fd 4 out, NUL-terminated JSON messages; no
port, no network, no Python package beyond the standard library).

Opens the report of `riskroute plan --out` from file://, waits until it has drawn itself, and
checks: no console error, warning-level CSP report or uncaught exception; the title; every
mission item with a position drawn as a `.waypoint` whose `data-seq` is its item number; the
layer switches are <input>s inside #layers; switching the risk layer and an overlay changes the
picture and switching back restores it (screenshots compared); hovering a waypoint fills the
info panel and highlights the same item on the profile.

Chromium: $RISKROUTE_CHROMIUM, else `chromium`, `chromium-browser` or `google-chrome` on PATH;
skipped with a message when none runs. RISKROUTE_REPORT_SCREENSHOT=FILE also writes the
screenshot of the report (the README's docs/report.png) to FILE.
"""

import json
import os
import select
import shutil
import subprocess
import tempfile
import time
import unittest
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BIN = os.environ.get("RISKROUTE_BIN", str(ROOT / "target" / "debug" / "riskroute"))
POSITIONAL = {16, 21, 22}  # NAV_WAYPOINT, NAV_LAND, NAV_TAKEOFF
WIDTH, HEIGHT = 1400, 1400


def find_chromium():
    """Path of a Chromium to use, or (None, why not)."""
    env = os.environ.get("RISKROUTE_CHROMIUM")
    if env:
        if os.path.isfile(env) and os.access(env, os.X_OK):
            return env, None
        return None, f"RISKROUTE_CHROMIUM={env} is not an executable file"
    for name in ("chromium", "chromium-browser", "google-chrome"):
        p = shutil.which(name)
        if p:
            return p, None
    return None, "no chromium, chromium-browser or google-chrome on PATH (install the chromium package)"


class Cdp:
    """A minimal DevTools protocol client over Chromium's --remote-debugging-pipe."""

    def __init__(self, chromium, user_data_dir):
        to_chrome_r, self._to_chrome = os.pipe()
        self._from_chrome, from_chrome_w = os.pipe()

        def fds():
            # Via fresh descriptors, so neither dup2 is a no-op that keeps close-on-exec, and
            # neither overwrites the other's source.
            a, b = os.dup(to_chrome_r), os.dup(from_chrome_w)
            os.dup2(a, 3)
            os.dup2(b, 4)
            os.set_inheritable(3, True)
            os.set_inheritable(4, True)

        self.proc = subprocess.Popen(
            [
                chromium,
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-quic",
                "--no-first-run",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--hide-scrollbars",
                "--force-device-scale-factor=1",
                f"--window-size={WIDTH},{HEIGHT}",
                f"--user-data-dir={user_data_dir}",
                "--remote-debugging-pipe",
                "about:blank",
            ],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            close_fds=False,
            preexec_fn=fds,
        )
        os.close(to_chrome_r)
        os.close(from_chrome_w)
        self._buf = b""
        self._next = 0
        self.events = []
        self.session = None

    def close(self):
        try:
            self.call("Browser.close", timeout=5)
        except Exception:
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        for fd in (self._to_chrome, self._from_chrome):
            try:
                os.close(fd)
            except OSError:
                pass

    def _read_message(self, deadline):
        while b"\0" not in self._buf:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError("no answer from Chromium")
            r, _, _ = select.select([self._from_chrome], [], [], left)
            if r:
                chunk = os.read(self._from_chrome, 1 << 20)
                if not chunk:
                    raise ConnectionError("Chromium closed the DevTools pipe")
                self._buf += chunk
        msg, self._buf = self._buf.split(b"\0", 1)
        return json.loads(msg)

    def call(self, method, params=None, session=True, timeout=30):
        self._next += 1
        msg = {"id": self._next, "method": method, "params": params or {}}
        if session and self.session:
            msg["sessionId"] = self.session
        os.write(self._to_chrome, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + timeout
        while True:
            m = self._read_message(deadline)
            if m.get("id") == self._next:
                if "error" in m:
                    raise RuntimeError(f"{method}: {m['error']}")
                return m.get("result", {})
            self.events.append(m)

    def evaluate(self, expr):
        r = self.call("Runtime.evaluate", {"expression": expr, "returnByValue": True})
        if "exceptionDetails" in r:
            raise RuntimeError(f"{expr}: {r['exceptionDetails']}")
        return r["result"].get("value")

    def wait_for(self, expr, timeout=60):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            v = self.evaluate(expr)
            if v:
                return v
            time.sleep(0.05)
        raise TimeoutError(f"timed out waiting for {expr}")

    def screenshot(self):
        import base64

        r = self.call("Page.captureScreenshot", {"format": "png"})
        return base64.b64decode(r["data"])

    def problems(self):
        """Console errors, CSP/network errors in the log and uncaught exceptions so far."""
        out = []
        for e in self.events:
            m, p = e.get("method"), e.get("params", {})
            if m == "Runtime.exceptionThrown":
                out.append(("exception", json.dumps(p["exceptionDetails"])[:400]))
            elif m == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
                out.append(("console", json.dumps(p.get("args"))[:400]))
            elif m == "Log.entryAdded" and p["entry"]["level"] == "error":
                out.append(("log", p["entry"].get("text", "")[:400]))
        return out


class ReportInChromium(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.chromium, why = find_chromium()
        if cls.chromium is None:
            raise unittest.SkipTest(f"browser test of the HTML report skipped: {why}")
        cls.tmp = tempfile.TemporaryDirectory(prefix="rr-report-")
        cls.out = Path(cls.tmp.name) / "plan"
        subprocess.run([BIN, "plan", "--out", str(cls.out)], check=True, stdout=subprocess.DEVNULL)
        cls.name = json.loads((cls.out / "path.json").read_text())["name"]
        cls.plan = json.loads((cls.out / f"{cls.name}.plan").read_text())

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_report_renders_every_waypoint_and_switches_layers(self):
        profile = tempfile.TemporaryDirectory(prefix="rr-chromium-")
        cdp = Cdp(self.chromium, profile.name)
        try:
            target = cdp.call("Target.createTarget", {"url": "about:blank"}, session=False)
            cdp.session = cdp.call(
                "Target.attachToTarget", {"targetId": target["targetId"], "flatten": True}, session=False
            )["sessionId"]
            for domain in ("Runtime", "Log", "Page"):
                cdp.call(f"{domain}.enable")
            cdp.call(
                "Emulation.setDeviceMetricsOverride",
                {"width": WIDTH, "height": HEIGHT, "deviceScaleFactor": 1, "mobile": False},
            )
            url = (self.out / f"{self.name}.html").as_uri()
            cdp.call("Page.navigate", {"url": url})
            cdp.wait_for("document.body && document.body.dataset.ready === '1' && document.body.dataset.raster")
            self.assertEqual(cdp.evaluate("document.title"), f"riskroute — {self.name}")

            # Every positional mission item is drawn, numbered as in the .plan (doJumpId).
            want = [it["doJumpId"] for it in self.plan["mission"]["items"] if it["command"] in POSITIONAL]
            drawn = cdp.evaluate(
                """Array.from(document.querySelectorAll('.waypoint')).map(e => {
                     const r = e.getBoundingClientRect();
                     const m = document.getElementById('map').getBoundingClientRect();
                     const inside = r.width > 0 && r.left >= m.left - 1 && r.right <= m.right + 1
                       && r.top >= m.top - 1 && r.bottom <= m.bottom + 1;
                     return [Number(e.dataset.seq), inside, getComputedStyle(e).visibility];
                   })"""
            )
            self.assertEqual(sorted(s for s, _, _ in drawn), sorted(want))
            self.assertTrue(all(inside and vis == "visible" for _, inside, vis in drawn), drawn)

            # The layer switches.
            inputs = cdp.evaluate(
                "Array.from(document.querySelectorAll('#layers input')).map(i => [i.type, i.value])"
            )
            self.assertIn(["radio", "fatality"], inputs)
            self.assertIn(["checkbox", "buildings"], inputs)
            self.assertEqual(
                cdp.evaluate("document.querySelectorAll('#layers *:not(fieldset):not(legend):not(label):not(input)').length"),
                0,
            )

            def switch(selector):
                before = cdp.evaluate("document.body.dataset.raster")
                cdp.evaluate(f"document.querySelector({json.dumps(selector)}).click()")
                cdp.wait_for(f"document.body.dataset.raster !== {json.dumps(before)}")
                return cdp.screenshot()

            first = cdp.screenshot()
            fatality = switch("#layers input[value=fatality]")
            self.assertNotEqual(first, fatality, "switching the risk layer changes the picture")
            no_buildings = switch("#layers input[value=buildings]")
            self.assertNotEqual(fatality, no_buildings, "hiding the buildings changes the picture")
            switch("#layers input[value=buildings]")
            back = switch("#layers input[value=total]")
            self.assertEqual(first, back, "switching back restores the first picture")

            # Hover a waypoint: its numbers in the info panel, the same item lit on the profile.
            seq = want[len(want) // 2]
            x, y = cdp.evaluate(
                f"""(() => {{ const r = document.querySelector('.waypoint[data-seq="{seq}"]').getBoundingClientRect();
                     return [r.left + r.width / 2, r.top + r.height / 2]; }})()"""
            )
            cdp.call("Input.dispatchMouseEvent", {"type": "mouseMoved", "x": x, "y": y})
            info = cdp.evaluate("document.getElementById('info').textContent")
            self.assertIn(f"Item {seq}:", info)
            for field in ("lat / lon", "height above ground", "distance from takeoff", "time from takeoff", "C_total"):
                self.assertIn(field, info)
            self.assertEqual(
                cdp.evaluate(f"""document.querySelector('.profile-point[data-seq="{seq}"]').classList.contains('hl')"""),
                True,
            )
            shot = os.environ.get("RISKROUTE_REPORT_SCREENSHOT")
            if shot:
                Path(shot).write_bytes(cdp.screenshot())
            self.assertEqual(cdp.problems(), [])
        finally:
            cdp.close()
            profile.cleanup()


if __name__ == "__main__":
    unittest.main()
