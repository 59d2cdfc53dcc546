"""What /proc tells about processes (Linux), shared by both processes: a process's start time
(with its pid, a name no later process reuses) and its descendants."""
from __future__ import annotations


def _stat_fields(pid: int) -> list[str] | None:
    """Fields 3.. of /proc/PID/stat (after the command name, which is in parentheses and may
    hold spaces or ')'), or None if there is no such process."""
    try:
        with open(f"/proc/{int(pid)}/stat", "rb") as fh:
            line = fh.read().decode("ascii", "replace")
    except OSError:
        return None
    return line[line.rfind(")") + 2:].split()


def process_start(pid: int) -> str | None:
    """The start time of process ``pid`` (clock ticks since boot, field 22 of /proc/PID/stat),
    or None if there is no such process."""
    f = _stat_fields(pid)
    return f[19] if f is not None and len(f) > 19 else None


def descendants(pid: int) -> set[int]:
    """``pid`` and every process below it (a ``--fsw`` command may be a shell)."""
    import os
    kids: dict[int, list[int]] = {}
    for ent in os.listdir("/proc"):
        if ent.isdigit():
            f = _stat_fields(int(ent))
            if f is not None and len(f) > 1 and f[1].lstrip("-").isdigit():
                kids.setdefault(int(f[1]), []).append(int(ent))
    out, todo = set(), [pid]
    while todo:
        p = todo.pop()
        if p not in out:
            out.add(p)
            todo.extend(kids.get(p, []))
    return out


def threads(pid: int) -> list[int]:
    """The thread ids of ``pid`` and of its descendants."""
    import os
    out = []
    for p in descendants(pid):
        try:
            out.extend(int(t) for t in os.listdir(f"/proc/{p}/task"))
        except OSError:
            pass
    return out


def inodes_connected_to(port: int) -> set[str]:
    """Socket inodes of ESTABLISHED TCP connections (this network namespace) whose remote end
    is local port ``port``: the client side of every connection to a listener on it."""
    out = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            with open(table, encoding="ascii") as fh:
                rows = fh.read().splitlines()[1:]
        except OSError:
            continue
        for row in rows:
            f = row.split()
            if len(f) > 9 and f[3] == "01" and int(f[2].rsplit(":", 1)[1], 16) == port:
                out.add(f[9])
    return out


def socket_inodes(pids) -> set[str]:
    """The inodes of the sockets that processes ``pids`` hold open (those we may read)."""
    import os
    out = set()
    for p in pids:
        try:
            fds = os.listdir(f"/proc/{p}/fd")
        except OSError:
            continue
        for fd in fds:
            try:
                target = os.readlink(f"/proc/{p}/fd/{fd}")
            except OSError:
                continue
            if target.startswith("socket:["):
                out.add(target[8:-1])
    return out
