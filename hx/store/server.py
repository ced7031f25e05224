"""hx-server: an MLflow tracking server on a real PostgreSQL, artifacts served through it.

``hx-server [--host H] [--port N] [--data-dir DIR]`` keeps everything under DIR (default
``./hx-server``): ``DIR/postgres`` is the PostgreSQL cluster (``initdb`` on first use, then reused, so
stopping and starting again keeps every run), ``DIR/artifacts`` the artifact store that clients reach
through the server (``--serve-artifacts``), ``DIR/postgres.log`` and ``DIR/mlflow.log`` the logs. It
prints the ``tracking.uri=http://H:N`` to give ``hx-run``; Ctrl-C or SIGTERM stops MLflow, then
PostgreSQL (``pg_ctl stop -m fast``).

Where PostgreSQL comes from and the OS user it runs as: ``hx.store.postgres``. Only the MLflow
server talks to PostgreSQL, through psycopg 3 (SQLAlchemy 2.1 reads a plain ``postgresql://`` URI as
its psycopg dialect; in ``hx[server]``); the server gets that URI, password included, as
MLFLOW_BACKEND_STORE_URI (= ``--backend-store-uri``), which keeps it out of ``ps``.
"""
from __future__ import annotations

import argparse
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

from hx.store.postgres import Postgres


def wait_http(url: str, timeout_s: float, proc: subprocess.Popen | None = None, log: Path | None = None) -> None:
    """Wait until ``url`` answers 200; fail early (with the log's tail) if ``proc`` exits."""
    deadline = time.time() + timeout_s
    while True:
        try:
            with urllib.request.urlopen(url, timeout=2):
                return
        except OSError:
            tail = log.read_text()[-3000:] if log and log.is_file() else ""
            if proc is not None and proc.poll() is not None:
                raise RuntimeError(f"mlflow server exited with code {proc.returncode}:\n{tail}") from None
            if time.time() > deadline:
                raise RuntimeError(f"{url} did not answer within {timeout_s:.0f} s:\n{tail}") from None
            time.sleep(0.3)


class MlflowServer:
    """``mlflow server`` on a backend store, artifacts proxied from ``data_dir/artifacts``.

    Args:
        data_dir: hx-server's data directory (artifacts and mlflow.log go there).
        host: the interface to bind (127.0.0.1, a node's address, or 0.0.0.0).
        port: TCP port.
        workers: uvicorn worker processes.
        allowed_hosts: extra Host headers to accept (MLflow's DNS-rebinding guard) beyond its defaults.
    """

    def __init__(self, data_dir: str | os.PathLike, host: str = "127.0.0.1", port: int = 5000, workers: int = 2,
                 allowed_hosts: list[str] | None = None) -> None:
        self.data_dir = Path(data_dir).resolve()
        self.host, self.port, self.workers = host, port, workers
        self.allowed_hosts = list(allowed_hosts or [])
        self.log = self.data_dir / "mlflow.log"
        self.proc: subprocess.Popen | None = None

    @property
    def url(self) -> str:
        """What clients use: ``http://HOST:PORT`` (this machine's name when bound to 0.0.0.0)."""
        host = socket.getfqdn() if self.host in ("0.0.0.0", "::") else self.host
        return f"http://{socket.gethostname() if host.startswith('localhost') else host}:{self.port}"

    def _hosts(self) -> list[str]:
        if self.host.startswith("127.") and not self.allowed_hosts:
            return []  # MLflow's defaults (localhost, private IPs) cover loopback
        from mlflow.server.security_utils import get_default_allowed_hosts

        names = {socket.gethostname(), socket.getfqdn(), self.host} - {"0.0.0.0", "::"}
        own = [n for name in sorted(names) for n in (name, f"{name}:{self.port}")]
        return get_default_allowed_hosts() + own + self.allowed_hosts

    def start(self, backend_uri: str, timeout_s: float = 180) -> None:
        """Start the server on ``backend_uri`` and wait until ``/health`` answers."""
        mlflow = Path(sys.executable).parent / "mlflow"
        cmd = [str(mlflow) if mlflow.is_file() else "mlflow", "server", "--serve-artifacts",
               "--artifacts-destination", str(self.data_dir / "artifacts"),
               "--host", self.host, "--port", str(self.port), "--workers", str(self.workers)]
        if self._hosts():
            cmd += ["--allowed-hosts", ",".join(self._hosts())]
        (self.data_dir / "artifacts").mkdir(parents=True, exist_ok=True)
        env = {**os.environ, "MLFLOW_BACKEND_STORE_URI": backend_uri,  # = --backend-store-uri, kept out of `ps`
               # MLflow 3's server jobs (GenAI scorers; hx has none) start about ten huey worker processes
               "MLFLOW_SERVER_ENABLE_JOB_EXECUTION": "false"}
        with open(self.log, "a") as log:
            self.proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                         cwd=self.data_dir, start_new_session=True, env=env)
        wait_http(f"http://{'127.0.0.1' if self.host in ('0.0.0.0', '::') else self.host}:{self.port}/health",
                  timeout_s, self.proc, self.log)

    def stop(self, sig: int = signal.SIGTERM) -> None:
        """Stop the server's whole process group (SIGTERM, SIGKILL after 30 s)."""
        if self.proc is None or self.proc.poll() is not None:
            return
        try:
            os.killpg(self.proc.pid, sig)
            self.proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait()
        except ProcessLookupError:
            pass


def main(argv: list[str] | None = None) -> int:
    """Console script ``hx-server``: run PostgreSQL and MLflow until Ctrl-C or SIGTERM."""
    parser = argparse.ArgumentParser(prog="hx-server", description=__doc__.split("\n\n")[0])
    parser.add_argument("--host", default="127.0.0.1", help="interface to bind (0.0.0.0 for a cluster's nodes)")
    parser.add_argument("--port", type=int, default=5000, help="the MLflow server's port (default 5000)")
    parser.add_argument("--data-dir", default="hx-server", help="cluster and artifacts (default ./hx-server)")
    parser.add_argument("--workers", type=int, default=2, help="MLflow server worker processes (default 2)")
    parser.add_argument("--allowed-hosts", default="", help="extra comma-separated Host headers to accept")
    args = parser.parse_args(argv)
    if not 0 < args.port < 65536:
        parser.error(f"--port {args.port}: expected 1..65535")
    signal.signal(signal.SIGTERM, signal.default_int_handler)  # SIGTERM = Ctrl-C
    pg = server = None
    try:
        pg = Postgres(args.data_dir)
        hosts = [h for h in args.allowed_hosts.split(",") if h]
        server = MlflowServer(args.data_dir, args.host, args.port, args.workers, hosts)
        pg.start()
        print(f"[hx-server] PostgreSQL {pg.cluster} on 127.0.0.1:{pg.port}", flush=True)
        server.start(pg.uri)
        print(f"[hx-server] MLflow on {server.url} (artifacts {server.data_dir / 'artifacts'}, log {server.log})\n"
              f"[hx-server] pass to hx-run:  tracking.uri={server.url}\n[hx-server] Ctrl-C stops", flush=True)
        proc = server.proc
        if proc is None:
            raise RuntimeError("MlflowServer.start did not start mlflow server")
        while proc.poll() is None:
            time.sleep(1)
        print(f"[hx-server] mlflow server exited with code {proc.returncode}; see {server.log}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("[hx-server] stopping", flush=True)
        return 0
    except (RuntimeError, OSError) as err:
        print(f"[hx-server] {err}", file=sys.stderr)
        return 1
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        for part in (server, pg):
            if part is not None:
                part.stop()


if __name__ == "__main__":
    sys.exit(main())
