"""Take docs/ui_grouped_by_method.png: the MLflow UI's runs table of a real smoke sweep, grouped by method.

``make ui-shot`` runs this (after installing the UI server and chromium when they are missing):

1. a smoke sweep, ``hx-run -m env=acrobot method=ours,disagreement,random seed=0,1 scale=smoke``, into a
   store in a temporary directory (nothing is written to the checkout's store);
2. the view a user gets by pressing *Group by* -> ``method`` and *Chart view* saved as the experiment's
   shared view (the experiment tag ``mlflow.sharedViewState.<key>``, what the UI's own *Share* button
   writes), so that one URL opens it;
3. ``mlflow ui`` on a free loopback port, and headless chromium's ``--screenshot`` of that URL, with a
   virtual-time budget for the React app to fetch the runs and draw the charts.

Usage: ``python docs/ui_shot.py [--out PNG] [--keep DIR]`` (``--keep``: make the store in DIR and leave it).
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SWEEP = ["env=acrobot", "method=ours,disagreement,random", "seed=0,1", "scale=smoke"]
SHARE_KEY = "hx-grouped-by-method"
VIEW = {  # the runs page's state as the UI keeps it: group by the tag `method`, charts of the groups' means
    "groupBy": {"aggregateFunction": "average", "groupByKeys": [{"mode": "tag", "groupByData": "method"}]},
    "useGroupedValuesInCharts": True,
    "hideEmptyCharts": True,
    "chartsSearchFilter": "^coverage$",  # a regular expression: the jobs' own coverage chart
    "runListHidden": False,
}
WINDOW = (1500, 720)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _bin(name: str) -> str:
    here = Path(sys.executable).parent / name
    return str(here) if here.exists() else name


def chromium() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        found = shutil.which(name)
        if found:
            return found
    raise SystemExit("ui_shot: no chromium on PATH; `make ui-shot` installs it (apt-get install -y chromium)")


def sweep(store: Path) -> str:
    """Run the smoke sweep into ``store``/mlflow.db; its tracking URI."""
    uri = f"sqlite:///{store / 'mlflow.db'}"
    env = {**os.environ, "MLFLOW_TRACKING_URI": "", "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS", "1")}
    subprocess.run([_bin("hx-run"), "-m", *SWEEP, f"tracking.uri={uri}", f"hydra.sweep.dir={store / 'multirun'}"],
                   cwd=store, env=env, check=True, stdout=subprocess.DEVNULL)
    return uri


def share_view(uri: str) -> str:
    """Save :data:`VIEW` as the experiment's shared view; the experiment's id."""
    from mlflow.tracking import MlflowClient

    client = MlflowClient(uri)
    experiment = client.get_experiment_by_name("hx")
    client.set_experiment_tag(experiment.experiment_id, f"mlflow.sharedViewState.{SHARE_KEY}", json.dumps(VIEW))
    return experiment.experiment_id


def serve(uri: str, port: int, log: Path) -> subprocess.Popen:
    """``mlflow ui`` on 127.0.0.1:``port``, once it answers."""
    with log.open("w") as out:
        server = subprocess.Popen([_bin("mlflow"), "ui", "--backend-store-uri", uri, "--host", "127.0.0.1",
                                   "--port", str(port)], stdout=out, stderr=subprocess.STDOUT,
                                  env={**os.environ, "MLFLOW_SERVER_ENABLE_JOB_EXECUTION": "false"})  # no huey workers
    deadline = time.time() + 180
    while time.time() < deadline:
        try:
            urllib.request.urlopen(f"http://127.0.0.1:{port}/health", timeout=2)
            return server
        except OSError:
            if server.poll() is not None:
                raise SystemExit(f"ui_shot: mlflow ui exited {server.returncode}; its log: {log}") from None
            time.sleep(1)
    server.terminate()
    raise SystemExit(f"ui_shot: mlflow ui did not answer on port {port} within 180 s; its log: {log}")


class DevTools:
    """Chromium's DevTools protocol over its websocket, with the standard library only: a JSON command
    out, its answer back (events in between are skipped)."""

    def __init__(self, ws_url: str) -> None:
        import base64
        from urllib.parse import urlparse

        url = urlparse(ws_url)
        self.sock = socket.create_connection((url.hostname, url.port), timeout=60)
        key = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall((f"GET {url.path} HTTP/1.1\r\nHost: {url.netloc}\r\nUpgrade: websocket\r\n"
                           f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n"
                           ).encode())
        head = b""
        while b"\r\n\r\n" not in head:
            head += self.sock.recv(1)
        if b" 101 " not in head.split(b"\r\n", 1)[0]:
            raise RuntimeError(f"ui_shot: chromium refused the DevTools websocket: {head[:200]!r}")
        self.next_id = 0

    def _exact(self, n: int) -> bytes:
        data = b""
        while len(data) < n:
            chunk = self.sock.recv(n - len(data))
            if not chunk:
                raise RuntimeError("ui_shot: chromium closed the DevTools websocket")
            data += chunk
        return data

    def _send(self, text: str) -> None:
        payload, mask = text.encode(), os.urandom(4)
        n = len(payload)
        size = bytes([0x80 | n]) if n < 126 else bytes([0x80 | 126]) + n.to_bytes(2, "big") if n < 65536 else \
            bytes([0x80 | 127]) + n.to_bytes(8, "big")
        self.sock.sendall(b"\x81" + size + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(payload)))

    def _receive(self) -> str:
        message = b""
        while True:
            first, second = self._exact(2)
            n = second & 0x7F
            n = int.from_bytes(self._exact(2 if n == 126 else 8), "big") if n >= 126 else n
            message += self._exact(n)
            if first & 0x80:  # the final frame of the message
                return message.decode()

    def call(self, method: str, **params) -> dict:
        self.next_id += 1
        self._send(json.dumps({"id": self.next_id, "method": method, "params": params}))
        while True:
            answer = json.loads(self._receive())
            if answer.get("id") == self.next_id:
                if "error" in answer:
                    raise RuntimeError(f"ui_shot: {method}: {answer['error']}")
                return answer["result"]


READY = """(() => { const text = document.body ? document.body.innerText : "";
  return text.includes("Group: ") && document.querySelectorAll(".js-plotly-plot").length > 0; })()"""  # rows, a chart
TIDY = """(() => { const close = document.querySelector('[data-component-id="mlflow.assistant.chat_panel.close"]');
  if (close) close.click(); return Boolean(close); })()"""  # MLflow 3's assistant panel, open at a first visit


def screenshot(url: str, out: Path, profile: Path, wait_s: float = 120, settle_s: float = 5) -> None:
    """Open ``url`` in headless chromium and save a PNG of the window once the page is drawn (:data:`READY`,
    then ``settle_s`` more for the charts' data), or after ``wait_s`` whatever is there."""
    import base64

    port = _free_port()
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars", "--disable-dev-shm-usage",
             f"--user-data-dir={profile}", f"--remote-debugging-port={port}", f"--window-size={WINDOW[0]},{WINDOW[1]}"]
    browser = subprocess.Popen([chromium(), *flags, "about:blank"], stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 60
        while True:
            try:
                pages = json.load(urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=2))
                page = next(p for p in pages if p.get("type") == "page")
                break
            except (OSError, StopIteration, ValueError):
                if time.time() > deadline or browser.poll() is not None:
                    raise SystemExit("ui_shot: headless chromium did not open its DevTools port") from None
                time.sleep(0.5)
        tools = DevTools(page["webSocketDebuggerUrl"])
        tools.call("Page.enable")
        tools.call("Emulation.setDeviceMetricsOverride", width=WINDOW[0], height=WINDOW[1], deviceScaleFactor=1,
                   mobile=False)
        tools.call("Page.navigate", url=url)
        deadline = time.time() + wait_s
        while time.time() < deadline:
            if tools.call("Runtime.evaluate", expression=READY, returnByValue=True)["result"].get("value"):
                break
            time.sleep(1)
        else:
            print(f"ui_shot: the page was not drawn within {wait_s:.0f} s; taken as it is", file=sys.stderr)
        tools.call("Runtime.evaluate", expression=TIDY, returnByValue=True)
        time.sleep(settle_s)
        shot = tools.call("Page.captureScreenshot", format="png")
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_bytes(base64.b64decode(shot["data"]))
    finally:
        browser.terminate()
        browser.wait(timeout=30)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "ui_grouped_by_method.png")
    parser.add_argument("--keep", type=Path, help="make the store here and leave it (default: a temporary one)")
    args = parser.parse_args(argv)
    work = args.keep or Path(tempfile.mkdtemp(prefix="hx-ui-shot-"))
    work.mkdir(parents=True, exist_ok=True)
    try:
        uri = sweep(work) if not (work / "mlflow.db").exists() else f"sqlite:///{work / 'mlflow.db'}"
        experiment_id = share_view(uri)
        port = _free_port()
        server = serve(uri, port, work / "mlflow-ui.log")
        try:
            url = (f"http://127.0.0.1:{port}/#/experiments/{experiment_id}/runs"
                   f"?viewStateShareKey={SHARE_KEY}&compareRunsMode=CHART")
            screenshot(url, args.out.resolve(), work / "chromium")
        finally:
            server.terminate()
            server.wait(timeout=30)
        print(f"ui_shot: wrote {args.out} from {url}")
    finally:
        if args.keep is None:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
