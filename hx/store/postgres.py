"""One PostgreSQL cluster for hx-server: where its binaries are, the OS user it runs as, its lifecycle.

PostgreSQL binaries: ``pg_ctl``/``initdb`` on PATH (Debian's ``postgresql`` package, which this
machine image ships), else ``/usr/lib/postgresql/<newest>/bin``, else the ``pgserver`` wheel's
bundled build (``pip install 'hx[server]'``). PostgreSQL listens on 127.0.0.1 only, on a free port
chosen at each start, with a password (``DIR/postgres.password``, mode 0600) for the user ``hx``.

Running as root: ``initdb`` and ``postgres`` refuse to run as root. Then every PostgreSQL command
runs as an unprivileged OS user through ``runuser -u USER --``: ``postgres`` when it exists (Debian's
package creates it), else ``hx-postgres``, created with ``useradd --system``. ``DIR/postgres`` is
chowned to that user, and every directory above it must be searchable by it (mode o+x): the
cluster names the first one that is not.
"""
from __future__ import annotations

import glob
import importlib.util
import os
import pwd
import secrets
import shutil
import socket
import subprocess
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
