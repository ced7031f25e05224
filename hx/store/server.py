"""hx-server: an MLflow tracking server on a real PostgreSQL, artifacts served through it.

``hx-server [--host H] [--port N] [--data-dir DIR]`` keeps everything under DIR (default
``./hx-server``): ``DIR/postgres`` is the PostgreSQL cluster (``initdb`` on first use, then reused, so
stopping and starting again keeps every run), ``DIR/artifacts`` the artifact store that clients reach
through the server (``--serve-artifacts``), ``DIR/postgres.log`` and ``DIR/mlflow.log`` the logs. It
prints the ``tracking.uri=http://H:N`` to give ``hx-run``; Ctrl-C or SIGTERM stops MLflow, then
PostgreSQL (``pg_ctl stop -m fast``).

PostgreSQL binaries: ``pg_ctl``/``initdb`` on PATH (Debian's ``postgresql`` package, which this
machine image ships), else ``/usr/lib/postgresql/<newest>/bin``, else the ``pgserver`` wheel's
bundled build (``pip install 'hx[server]'``). PostgreSQL listens on 127.0.0.1 only, on a free port
chosen at each start, with a password (``DIR/postgres.password``, mode 0600) for the user ``hx``;
only the MLflow server talks to it, through psycopg 3 (SQLAlchemy 2.1 reads a plain ``postgresql://``
URI as its psycopg dialect; in ``hx[server]``); the server gets that URI, password included, as
MLFLOW_BACKEND_STORE_URI (= ``--backend-store-uri``), which keeps it out of ``ps``.

Running as root: ``initdb`` and ``postgres`` refuse to run as root. Then every PostgreSQL command
runs as an unprivileged OS user through ``runuser -u USER --``: ``postgres`` when it exists (Debian's
package creates it), else ``hx-postgres``, created with ``useradd --system``. ``DIR/postgres`` is
chowned to that user, and every directory above it must be searchable by it (mode o+x): hx-server
names the first one that is not.
"""
from __future__ import annotations

import argparse
import glob
import importlib.util
import os
import pwd
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

PG_USER = "hx"
DATABASE = "mlflow"


def free_port(host: str = "127.0.0.1") -> int:
    """A TCP port that nothing listens on at ``host`` right now."""
    with socket.socket() as sock:
        sock.bind((host, 0))
        return sock.getsockname()[1]


def postgres_bin() -> Path:
    """The directory holding ``pg_ctl``, ``initdb`` and ``postgres``."""
    found = shutil.which("pg_ctl")
    if found and shutil.which("initdb"):
        return Path(os.path.realpath(found)).parent
    versions = sorted(glob.glob("/usr/lib/postgresql/*/bin/pg_ctl"), key=lambda p: int(Path(p).parts[-3]))
    if versions:
        return Path(versions[-1]).parent
    spec = importlib.util.find_spec("pgserver")
    if spec and spec.origin and (Path(spec.origin).parent / "pginstall/bin/pg_ctl").is_file():
        return Path(spec.origin).parent / "pginstall/bin"
    raise RuntimeError("no PostgreSQL found: expected pg_ctl and initdb on PATH, in /usr/lib/postgresql/*/bin, "
                       "or the pgserver wheel; install Debian's `postgresql` or `pip install 'hx[server]'`")


def os_user() -> str | None:
    """The unprivileged user PostgreSQL runs as when we are root (created if missing), else None."""
    if os.geteuid() != 0:
        return None
    for name in ("postgres", "hx-postgres"):
        try:
            pwd.getpwnam(name)
            return name
        except KeyError:
            pass
    subprocess.run(["useradd", "--system", "--no-create-home", "--shell", "/usr/sbin/nologin", "hx-postgres"],
                   check=True, capture_output=True)
    return "hx-postgres"


class Postgres:
    """One PostgreSQL cluster in ``data_dir/postgres``, serving database ``mlflow`` on 127.0.0.1.

    Args:
        data_dir: hx-server's data directory (the cluster is ``data_dir/postgres``).
        port: TCP port on 127.0.0.1; None picks a free one.
    """

    def __init__(self, data_dir: str | os.PathLike, port: int | None = None) -> None:
        self.data_dir = Path(data_dir).resolve()
        self.cluster = self.data_dir / "postgres"
        self.port = port or free_port()
        self.bin = postgres_bin()
        self.user = os_user()
        self.password_file = self.data_dir / "postgres.password"

    def _run(self, *args: str, check: bool = True) -> subprocess.CompletedProcess:
        prefix = ["runuser", "-u", self.user, "--"] if self.user else []
        proc = subprocess.run(prefix + list(args), capture_output=True, text=True, cwd="/")
        if check and proc.returncode != 0:
            raise RuntimeError(f"`{' '.join(args)}` failed (exit {proc.returncode}):\n{proc.stdout}{proc.stderr}")
        return proc

    def _check_reachable(self) -> None:
        if not self.user:
            return
        for parent in reversed(self.cluster.parents):
            if not os.stat(parent).st_mode & 0o001 and os.stat(parent).st_uid != pwd.getpwnam(self.user).pw_uid:
                raise RuntimeError(f"--data-dir {self.data_dir}: PostgreSQL runs as OS user {self.user!r} (we are "
                                   f"root), who cannot enter {parent} (mode {oct(os.stat(parent).st_mode & 0o777)}); "
                                   f"`chmod o+x {parent}` or pick a data directory under a searchable path")

    def initdb(self) -> None:
        """Create the cluster (user ``hx``, password auth) unless ``data_dir/postgres`` holds one."""
        self.data_dir.mkdir(parents=True, exist_ok=True)
        self._check_reachable()
        if (self.cluster / "PG_VERSION").is_file():
            return
        if self.cluster.exists() and any(self.cluster.iterdir()):
            raise RuntimeError(f"{self.cluster} exists, is not empty and holds no PostgreSQL cluster (no PG_VERSION)")
        self.cluster.mkdir(mode=0o700, exist_ok=True)
        password = secrets.token_urlsafe(24)
        pwfile = self.data_dir / ".initdb-password"  # readable by the cluster's owner only, removed below
        for path in (self.password_file, pwfile):
            path.unlink(missing_ok=True)
            with os.fdopen(os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600), "w") as handle:
                handle.write(password)
        if self.user:
            pw = pwd.getpwnam(self.user)
            for path in (self.cluster, pwfile):
                os.chown(path, pw.pw_uid, pw.pw_gid)
        try:
            self._run(str(self.bin / "initdb"), "-D", str(self.cluster), "-U", PG_USER, "--auth=scram-sha-256",
                      f"--pwfile={pwfile}", "--encoding=UTF8", "--no-instructions")
        finally:
            pwfile.unlink(missing_ok=True)

    @property
    def uri(self) -> str:
        """The SQLAlchemy URI of database ``mlflow`` (psycopg driver)."""
        return f"postgresql://{PG_USER}:{self.password_file.read_text().strip()}@127.0.0.1:{self.port}/{DATABASE}"

    def running(self) -> bool:
        """Whether the cluster's postmaster is up (``pg_ctl status``)."""
        return self._run(str(self.bin / "pg_ctl"), "-D", str(self.cluster), "status", check=False).returncode == 0

    def start(self) -> None:
        """initdb if needed, start the server (waiting until it accepts connections), create ``mlflow``."""
        self.initdb()
        opts = f"-c listen_addresses=127.0.0.1 -p {self.port} -c unix_socket_directories=''"
        self._run(str(self.bin / "pg_ctl"), "-D", str(self.cluster), "-l", str(self.cluster / "postgres.log"),
                  "-o", opts, "-w", "-t", "60", "start")
        self._create_database()

    def _create_database(self) -> None:
        try:
            import psycopg
        except ImportError as err:
            raise RuntimeError("MLflow needs psycopg for postgresql:// stores: pip install 'hx[server]'") from err
        conn = psycopg.connect(host="127.0.0.1", port=self.port, user=PG_USER, dbname="postgres",
                               password=self.password_file.read_text().strip(), autocommit=True)
        try:
            with conn.cursor() as cur:
                cur.execute("SELECT 1 FROM pg_database WHERE datname = %s", (DATABASE,))
                if cur.fetchone() is None:
                    cur.execute(f"CREATE DATABASE {DATABASE}")
        finally:
            conn.close()

    def stop(self) -> None:
        """Stop the server (fast shutdown: open sessions are ended, committed data is kept)."""
        if self.running():
            self._run(str(self.bin / "pg_ctl"), "-D", str(self.cluster), "-m", "fast", "-w", "-t", "60", "stop")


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
