"""Who may join a run: the per-run credential and the access-control list (PROTOCOL.md
section 2, "Who may join a run").

Every ``rtsim fly`` with the flight software behind the link closes its door three ways, all
zenoh 1.10 configuration, on loopback as on a remote link:

1. **Authentication**: zenoh's user/password authentication with a random per-run secret.
   The plant writes one ``user:password`` line to a file only its user can read (mode 0600,
   in a private 0700 directory), uses it as its ``transport/auth/usrpwd/dictionary_file`` and
   hands the flight software the file's *path* (``RTSIM_CREDENTIAL_FILE``; never the secret
   on a command line). A zenoh session without the credential is refused when it opens its
   transport: it never sees a key, let alone sends a frame.
2. **One session**: the plant accepts one remote session (``transport/unicast/max_sessions``;
   one more per ``--connect`` endpoint): once the flight software is connected, no second
   session is opened, credential or not.
3. **Access control**: default deny; the authenticated user may use the run's keys
   ``rtsim/{run_id}/**`` only.

This module is shared by both processes (the flight software never imports ``rt_sim``); the
remote TLS files of rt_sim/tools/security.py are built from the same pieces.
"""
from __future__ import annotations

import os
import secrets
import shutil
import stat
import tempfile
from dataclasses import dataclass
from pathlib import Path

from links.keys import check_run_id
from links.procfs import process_start

DEFAULT_USER = "fsw"
CREDENTIAL_ENV = "RTSIM_CREDENTIAL_FILE"     # the path of the flight software's credential

#: Every message type zenoh 1.10's ACL knows (an unknown name is a config error).
ACL_MESSAGES = (
    "put", "delete", "declare_subscriber", "query", "declare_queryable", "reply",
    "liveliness_token", "declare_liveliness_subscriber", "liveliness_query",
)


def check_user(user: str) -> str:
    if not isinstance(user, str) or not user or any(c in user for c in ":\r\n"):
        raise ValueError(f"user must be a non-empty name without ':' or newlines, not {user!r}")
    return user


def write_credentials(path: str | os.PathLike, user: str = DEFAULT_USER,
                      password: str | None = None) -> str:
    """Write one ``user:password`` line (zenoh's usrpwd dictionary format), mode 0600, and
    return the password (a random 32-character one unless given)."""
    check_user(user)
    if password is None:
        password = secrets.token_urlsafe(24)
    if not password or any(c in password for c in "\r\n"):
        raise ValueError("password must be non-empty and on one line")
    path = Path(path)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w", encoding="utf-8") as fh:
        fh.write(f"{user}:{password}\n")
    return password


def _lines(path: Path, what: str) -> list[str]:
    try:
        return path.read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise ValueError(f"cannot read {what} {str(path)!r}: {exc.strerror}") from None


def read_password(password_file: str | os.PathLike, user: str) -> str:
    """``user``'s password from a ``user:password`` file (ValueError, one line, if absent)."""
    path = Path(password_file)
    for line in _lines(path, "password file"):
        name, sep, pwd = line.partition(":")
        if sep and name == user and pwd:
            return pwd
    raise ValueError(f"password file {str(path)!r} has no 'user:password' line for {user!r}")


def read_credential(path: str | os.PathLike) -> tuple[str, str]:
    """(user, password) from a credential file: one ``user:password`` line, readable by its
    owner only (like an ssh key: a file others may read is refused, one line naming it)."""
    path = Path(path)
    try:
        mode = path.stat().st_mode
    except OSError as exc:
        raise ValueError(f"credential file {str(path)!r}: {exc.strerror}") from None
    if mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise ValueError(f"credential file {str(path)!r} is open to other users (mode "
                         f"{stat.S_IMODE(mode):04o}): chmod 600 it")
    lines = [ln for ln in _lines(path, "credential file") if ln.strip()]
    if len(lines) != 1 or ":" not in lines[0]:
        raise ValueError(f"credential file {str(path)!r}: expected one 'user:password' line")
    user, _, password = lines[0].partition(":")
    if not user or not password:
        raise ValueError(f"credential file {str(path)!r}: expected one 'user:password' line")
    return user, password


def run_keys(run_id: str) -> str:
    """``rtsim/{run_id}/**``: everything a run's two processes say to each other."""
    return f"rtsim/{check_run_id(run_id)}/**"


def acl_tree(run_id: str, subject: dict | None = None) -> dict:
    """The ``access_control`` section: deny by default; allow every message type, both ways,
    on :func:`run_keys` for remotes matching ``subject`` (``{}``: every remote; keys
    ``interfaces``, ``cert_common_names``, ``usernames``, ``link_protocols``, ``zids``, each a
    list; several keys must all match)."""
    subject = dict(subject or {})
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": [{
            "id": "run-keys",
            "messages": list(ACL_MESSAGES),
            "flows": ["ingress", "egress"],
            "permission": "allow",
            "key_exprs": [run_keys(run_id)],
        }],
        "subjects": [{"id": "run-peer", **subject}],
        "policies": [{"id": "run-peer-on-run-keys", "rules": ["run-keys"],
                      "subjects": ["run-peer"]}],
    }


def plant_auth_tree(run_id: str, dictionary_file: str | os.PathLike,
                    user: str = DEFAULT_USER) -> dict:
    """The plant's keys for a credential: its usrpwd dictionary, and the ACL confining
    ``user`` to the run's keys."""
    return {"transport/auth/usrpwd/dictionary_file": str(dictionary_file),
            "access_control": acl_tree(run_id, {"usernames": [check_user(user)]})}


def fsw_auth_tree(credential_file: str | os.PathLike) -> dict:
    """The flight software's keys for a credential file: the user and password it presents."""
    user, password = read_credential(credential_file)
    return {"transport/auth/usrpwd/user": user, "transport/auth/usrpwd/password": password}


OWNER_FILE = "owner"          # in a run's credential folder: "PID START" of the plant that made it
CREDENTIAL_DIR_PREFIX = "rtsim-"


def credential_base_dir() -> str:
    """Where run credentials live: ``$XDG_RUNTIME_DIR`` if usable (a per-user tmpfs), else the
    system's temporary directory."""
    base = os.environ.get("XDG_RUNTIME_DIR")
    if base and os.path.isdir(base) and os.access(base, os.W_OK):
        return base
    return tempfile.gettempdir()


def _owner_alive(owner: Path) -> bool | None:
    """Is the plant named in an owner file still running? None if the file is unreadable or
    malformed (then nothing can be told, and the folder is left alone)."""
    try:
        pid_s, start = owner.read_text(encoding="ascii").split()
        pid = int(pid_s)
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    if pid <= 0:
        return None
    now = process_start(pid)
    return now is not None and now == start


def remove_stale_credentials(base: str | os.PathLike | None = None) -> list[Path]:
    """Remove the credential folders of dead runs in ``base`` (default
    :func:`credential_base_dir`): every ``rtsim-<run id>-*`` directory that this user owns
    (not a symlink) whose owner file names a plant process that is gone (its pid absent, or
    reused by a process with another start time). A live run's folder, another user's, and
    one without a readable owner file are left alone. Returns the folders removed."""
    base = Path(base if base is not None else credential_base_dir())
    removed: list[Path] = []
    try:
        entries = list(os.scandir(base))
    except OSError:
        return removed
    uid = os.getuid()
    for ent in entries:
        if not ent.name.startswith(CREDENTIAL_DIR_PREFIX):
            continue
        try:
            st = ent.stat(follow_symlinks=False)
        except OSError:
            continue
        if not stat.S_ISDIR(st.st_mode) or st.st_uid != uid:
            continue
        if _owner_alive(Path(ent.path) / OWNER_FILE) is False:
            shutil.rmtree(ent.path, ignore_errors=True)
            if not os.path.lexists(ent.path):
                removed.append(Path(ent.path))
    return removed


@dataclass(frozen=True)
class RunCredential:
    """One run's credential: ``path`` (mode 0600, in a private 0700 directory) holds
    ``user:password``; :meth:`remove` deletes both when the run ends. The directory also
    holds ``owner`` ("PID START" of the process that made it), so that a later run can tell a
    dead run's folder from a live one's (:func:`remove_stale_credentials`)."""

    path: Path
    user: str = DEFAULT_USER

    @classmethod
    def create(cls, run_id: str, user: str = DEFAULT_USER) -> "RunCredential":
        check_run_id(run_id)
        d = Path(tempfile.mkdtemp(prefix=f"{CREDENTIAL_DIR_PREFIX}{run_id}-",
                                  dir=credential_base_dir()))   # mode 0700
        pid = os.getpid()
        fd = os.open(d / OWNER_FILE, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        with os.fdopen(fd, "w", encoding="ascii") as fh:
            fh.write(f"{pid} {process_start(pid)}\n")
        path = d / "credential"
        write_credentials(path, user)
        return cls(path, user)

    def remove(self) -> None:
        shutil.rmtree(self.path.parent, ignore_errors=True)


__all__ = [
    "ACL_MESSAGES", "CREDENTIAL_ENV", "DEFAULT_USER", "RunCredential", "acl_tree",
    "check_user", "credential_base_dir", "fsw_auth_tree", "plant_auth_tree",
    "read_credential", "read_password", "remove_stale_credentials", "run_keys",
    "write_credentials",
]
