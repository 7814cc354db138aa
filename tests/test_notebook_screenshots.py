"""The notebooks in a real browser: JupyterLab in headless Chromium, no console errors.

A session starts ``jupyter lab`` on a free loopback port with a random token, serving a copy
of ``notebooks/`` (so that JupyterLab's autosave cannot touch the committed files), and a
headless Chromium (Debian's ``chromium`` package; installed here with ``apt-get`` when running
as root and missing) driven over the DevTools protocol with ``websocket-client`` (a dependency
of ``jupyter_server``). Each notebook is opened, all its cells are run on a fresh kernel, and the
test asserts that every cell ran without an error output and that the browser logged no error
(console errors, uncaught exceptions, failed loads: this is where ipympl's "broken state" and
widget-manager errors show up). A full-height screenshot of each notebook is written to
``$TRICYCLE_SCREENSHOT_DIR`` (default: the test's temporary directory) for a human to look at.

Skipped with a message when Chromium cannot be found or installed, or when JupyterLab (the
``notebooks`` extra) is not installed.
"""

import base64
import itertools
import json
import os
import secrets
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest
from test_notebooks import NOTEBOOK_DIR, NOTEBOOKS

websocket = pytest.importorskip("websocket", reason="websocket-client (jupyter_server) needed")
pytest.importorskip("jupyterlab", reason="JupyterLab needed: pip install -e '.[notebooks]'")

#: Longest wait for one notebook's cells to run [s] (each takes well under a minute on an idle
#: machine; 04 took 2 min on a loaded one).
RUN_TIMEOUT = 150

#: Longest wait for the figures' first frames once the cells have run [s].
SETTLE_TIMEOUT = 60

#: Browser viewport [px]: tall enough for a whole notebook, so that nothing is resized (and
#: no figure redrawn) for the screenshot, which is clipped to the notebook's height.
VIEWPORT = (1280, 12000)

#: Console messages that are not errors of ours: the browser's own noise in a sandbox.
IGNORED = ("favicon.ico", "Failed to load resource: net::ERR_CONNECTION_REFUSED")


#: JupyterLab user settings of the session: no news pop-up over the notebook, and every cell
#: rendered (no windowing), so that one screenshot shows the whole notebook.
_SETTINGS = {
    "@jupyterlab/apputils-extension/notification": {"fetchNews": "false"},
    "@jupyterlab/notebook-extension/tracker": {"windowingMode": "none"},
}


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_http(url, timeout, proc):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"{proc.args[0]} exited with code {proc.returncode}")
        try:
            with urllib.request.urlopen(url, timeout=2) as r:
                return r.read()
        except OSError:
            time.sleep(0.25)
    raise TimeoutError(f"no answer from {url} within {timeout} s")


def _find_chromium():
    found = shutil.which("chromium") or shutil.which("chromium-browser")
    if found or os.geteuid() != 0 or shutil.which("apt-get") is None:
        return found
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    lock = "DPkg::Lock::Timeout=300"  # pytest-xdist workers may install at the same time
    install = ["apt-get", "-o", lock, "install", "-y", "-q", "--no-install-recommends", "chromium"]
    if subprocess.run(install, env=env, capture_output=True, timeout=600).returncode != 0:
        update = ["apt-get", "-o", lock, "update", "-q"]
        subprocess.run(update, env=env, capture_output=True, timeout=300)
        subprocess.run(install, env=env, capture_output=True, timeout=600)
    return shutil.which("chromium")


class _DevTools:
    """A minimal Chrome DevTools protocol client over one page's websocket."""

    def __init__(self, url):
        self._ws = websocket.create_connection(url, timeout=30, suppress_origin=True)
        self._ids = itertools.count(1)
        self.errors = []

    def _record(self, msg):
        method, p = msg.get("method"), msg.get("params", {})
        if method == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
            text = " ".join(str(a.get("value", a.get("description", ""))) for a in p["args"])
            self.errors.append(f"console.{p['type']}: {text}")
        elif method == "Runtime.exceptionThrown":
            d = p["exceptionDetails"]
            self.errors.append(f"exception: {d.get('exception', {}).get('description', d['text'])}")
        elif method == "Log.entryAdded" and p["entry"]["level"] == "error":
            self.errors.append(f"log: {p['entry']['text']} {p['entry'].get('url', '')}")

    def call(self, method, **params):
        i = next(self._ids)
        self._ws.send(json.dumps({"id": i, "method": method, "params": params}))
        while True:
            msg = json.loads(self._ws.recv())
            if msg.get("id") == i:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg.get("result", {})
            self._record(msg)

    def evaluate(self, expression):
        r = self.call(
            "Runtime.evaluate", expression=expression, awaitPromise=True, returnByValue=True
        )
        if "exceptionDetails" in r:
            raise RuntimeError(f"{expression[:60]}…: {r['exceptionDetails']}")
        return r["result"].get("value")

    def wait_for(self, expression, timeout, what, settle=0.0):
        """Poll ``expression`` until it has been true for ``settle`` seconds [s]."""
        deadline = time.monotonic() + timeout
        since = None
        while time.monotonic() < deadline:
            if not self.evaluate(expression):
                since = None
            elif since is None:
                since = time.monotonic()
            if since is not None and time.monotonic() - since >= settle:
                return
            time.sleep(0.5)
        raise TimeoutError(f"{what} not within {timeout} s")

    def close(self):
        self._ws.close()

    def errors_of_interest(self):
        return [e for e in self.errors if not any(s in e for s in IGNORED)]


@pytest.fixture(scope="session")
def chromium():
    path = _find_chromium()
    if path is None:
        pytest.skip("Chromium not found (Debian: apt-get install chromium; needs root to install)")
    return path


@pytest.fixture(scope="session")
def lab(tmp_path_factory):
    """A running JupyterLab over a copy of the notebooks: (base URL, token)."""
    root = tmp_path_factory.mktemp("lab")
    for p in NOTEBOOK_DIR.iterdir():
        if p.suffix in (".ipynb", ".py", ".toml"):
            shutil.copy(p, root / p.name)
    port, token = _free_port(), secrets.token_hex(16)
    cmd = [
        sys.executable,
        "-m",
        "jupyterlab",
        "--no-browser",
        f"--ServerApp.port={port}",
        "--ServerApp.ip=127.0.0.1",
        "--ServerApp.port_retries=0",
        f"--ServerApp.root_dir={root}",
        f"--IdentityProvider.token={token}",
        "--LabApp.expose_app_in_browser=True",
        "--ServerApp.open_browser=False",
    ]
    if os.geteuid() == 0:
        cmd.append("--allow-root")
    env = dict(
        os.environ,
        JUPYTER_CONFIG_DIR=str(root / ".config"),
        JUPYTERLAB_SETTINGS_DIR=str(root / ".settings"),
        JUPYTERLAB_WORKSPACES_DIR=str(root / ".workspaces"),
    )
    for plugin, settings in _SETTINGS.items():
        path = root / ".settings" / f"{plugin}.jupyterlab-settings"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(settings))
    log = (root / "lab.log").open("w")
    proc = subprocess.Popen(cmd, cwd=root, env=env, stdout=log, stderr=subprocess.STDOUT)
    base = f"http://127.0.0.1:{port}"
    try:
        _wait_http(f"{base}/api/status?token={token}", 60, proc)
        yield base, token
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
        log.close()


@pytest.fixture(scope="session")
def browser(chromium, tmp_path_factory):
    """A headless Chromium with a DevTools port: its base URL."""
    profile = tmp_path_factory.mktemp("chromium-profile")
    port = _free_port()
    cmd = [
        chromium,
        "--headless=new",
        f"--remote-debugging-port={port}",
        "--remote-debugging-address=127.0.0.1",
        f"--user-data-dir={profile}",
        "--no-first-run",
        "--no-default-browser-check",
        "--disable-gpu",
        "--disable-dev-shm-usage",
        "--disable-extensions",
        "--hide-scrollbars",
        f"--window-size={VIEWPORT[0]},900",
        "about:blank",
    ]
    if os.geteuid() == 0:
        cmd.insert(1, "--no-sandbox")  # Chromium's sandbox cannot run as root
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    base = f"http://127.0.0.1:{port}"
    try:
        _wait_http(f"{base}/json/version", 30, proc)
        yield base
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()


def _new_page(browser):
    req = urllib.request.Request(f"{browser}/json/new?about:blank", method="PUT")
    with urllib.request.urlopen(req, timeout=10) as r:
        target = json.loads(r.read())
    return target, _DevTools(target["webSocketDebuggerUrl"])


def _close_page(browser, target):
    with urllib.request.urlopen(f"{browser}/json/close/{target['id']}", timeout=10):
        pass


#: JavaScript: the notebook panel (headless, no widget has the focus: look it up by path).
_PANEL = (
    "(window.jupyterapp && Array.from(window.jupyterapp.shell.widgets('main'))"
    ".find(w => w.context && w.context.path.endsWith('.ipynb')))"
)
_READY = (
    f"(() => {{ const w = {_PANEL}; return !!(w && w.content && w.sessionContext "
    "&& w.sessionContext.session && w.sessionContext.session.kernel "
    "&& w.sessionContext.session.kernel.status === 'idle' && w.content.widgets.length); })()"
)
#: JavaScript: every code cell has run (an execution count) and the kernel is idle again.
_DONE = (
    f"(() => {{ const w = {_PANEL}; const k = w.sessionContext.session.kernel; "
    "const code = w.content.widgets.filter(c => c.model.type === 'code'); "
    "return k.status === 'idle' && code.every(c => c.model.executionCount !== null); })()"
)
#: JavaScript: every ipympl figure has pixels on its canvas.
_DRAWN = (
    "(() => Array.from(document.querySelectorAll('.jupyter-matplotlib-figure')).every(f => { "
    "const c = f.querySelector('canvas'); if (!c || !c.width || !c.height) return false; "
    "const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data; "
    "for (let i = 3; i < d.length; i += 4) if (d[i]) return true; return false; }))()"
)
#: JavaScript: the error outputs of the notebook's cells.
_ERRORS = (
    f"(() => {{ const w = {_PANEL}; const bad = []; w.content.widgets.forEach((c, i) => {{ "
    "if (c.model.type !== 'code') return; const o = c.model.outputs; "
    "for (let j = 0; j < o.length; j++) { const x = o.get(j).toJSON(); "
    "if (x.output_type === 'error') bad.push(`cell ${i}: ${x.ename}: ${x.evalue}`); } }); "
    "return bad; })()"
)

#: JavaScript: scroll the notebook to its top; the page height that shows it whole [px].
_HEIGHT = (
    f"(() => {{ const w = {_PANEL}; w.content.node.querySelectorAll('*').forEach("
    "n => { if (n.scrollTop) n.scrollTop = 0; }); w.content.node.scrollTop = 0; "
    "const cells = w.content.widgets; "
    "return Math.ceil(cells[cells.length - 1].node.getBoundingClientRect().bottom + 80); })()"
)


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_in_jupyterlab_without_console_errors(name, lab, browser, tmp_path):
    base, token = lab
    target, page = _new_page(browser)
    try:
        for domain in ("Runtime", "Log", "Page"):
            page.call(f"{domain}.enable")
        page.call(
            "Emulation.setDeviceMetricsOverride",
            width=VIEWPORT[0],
            height=VIEWPORT[1],
            deviceScaleFactor=1,
            mobile=False,
        )
        page.call("Page.navigate", url=f"{base}/lab/tree/{name}.ipynb?reset&token={token}")
        page.wait_for(_READY, 60, f"{name}: notebook open with an idle kernel")
        page.evaluate("window.jupyterapp.commands.execute('notebook:run-all-cells') && true")
        page.wait_for(_DONE, RUN_TIMEOUT, f"{name}: all cells run")
        # ipympl canvases get their first frame by a round trip (view → kernel "draw" → PNG)
        # that the kernel serves once the cells are done: wait for every one
        page.wait_for(_DRAWN, SETTLE_TIMEOUT, f"{name}: every figure drawn", settle=2.0)
        cell_errors = page.evaluate(_ERRORS)
        height = page.evaluate(_HEIGHT)
        clip = {"x": 0, "y": 0, "width": VIEWPORT[0], "height": min(height, VIEWPORT[1])}
        shot = page.call("Page.captureScreenshot", format="png", clip=clip | {"scale": 1})
        out = Path(os.environ.get("TRICYCLE_SCREENSHOT_DIR", tmp_path))
        out.mkdir(parents=True, exist_ok=True)
        (out / f"{name}.png").write_bytes(base64.b64decode(shot["data"]))
        page.evaluate(f"{_PANEL}.sessionContext.shutdown().then(() => true)")
        page.call("Runtime.evaluate", expression="0")  # drain the last events
    finally:
        page.close()
        _close_page(browser, target)
    assert cell_errors == [], f"{name}: cells failed in JupyterLab: {cell_errors}"
    assert page.errors_of_interest() == [], (
        f"{name}: browser console errors: {page.errors_of_interest()}"
    )
