"""Command-line entry points: ``safeconfirm serve`` (docs/SERVE.md)."""
from __future__ import annotations

import socket
import subprocess
import sys
from pathlib import Path

from kernel import ConfigError


def _err(text: str) -> None:
    sys.stderr.write(f"safeconfirm serve: {text}\n")


def start_opcua(opcua, cell_dir: Path, config_hash: str):
    """The OPC UA server in a process of its own, joined to the arbiter by a private socketpair."""
    ours, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_DGRAM)
    ours.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 1 << 18)
    resolve = lambda p: str((cell_dir / p).resolve()) if not Path(p).is_absolute() else p   # noqa: E731
    cmd = [sys.executable, "-m", "workcell.serve.opcua_egress", "--fd", str(theirs.fileno()),
           "--endpoint", opcua.endpoint, "--certificate", resolve(opcua.certificate),
           "--private-key", resolve(opcua.private_key), "--config-hash", config_hash]
    for t in opcua.trusted_clients:
        cmd += ["--trusted", resolve(t)]
    proc = subprocess.Popen(cmd, pass_fds=(theirs.fileno(),))
    theirs.close()
    return ours, proc


def cmd_serve(ns) -> int:
    from workcell.serve.config import load_cell
    from workcell.serve.loop import Serve
    path = Path(ns.cell)
    try:
        text = path.read_text()
    except OSError as exc:
        _err(f"{path}: cannot read: {exc.strerror}")
        return 2
    try:
        cfg, scfg = load_cell(text)
    except ConfigError as exc:
        _err(f"{path}: {exc.key}: {exc.rule}")
        return 1
    log_dir = Path(ns.log_dir) if ns.log_dir else (path.parent / scfg.log.dir
                                                   if not Path(scfg.log.dir).is_absolute() else Path(scfg.log.dir))
    feed = None
    if ns.http:
        from workcell.serve.feed import start_view
        try:
            feed = start_view(ns.http, cfg, path.name)
        except (OSError, ValueError) as exc:
            _err(f"--http {ns.http}: {exc}")
            return 2
    try:
        serve = Serve(cfg, scfg, log_dir, view_feed=feed.offer if feed else None, cell_name=path.name)
    except OSError as exc:
        _err(f"cannot start: {exc}")
        return 2
    if scfg.opcua is not None:
        ctl, proc = start_opcua(scfg.opcua, path.parent, cfg.hash)
        serve.attach_opcua(ctl, proc)
    serve.install_signals()
    host, port = serve.address
    sys.stderr.write(f"safeconfirm serve: {cfg.name}: listening on udp://{host}:{port}, deciding every "
                     f"{serve.cycle_ns / 1e6:g} ms, config hash {cfg.hash}, boot {serve.boot_id}, audit log "
                     f"{serve.log_path}\n")
    sys.stderr.flush()
    return serve.run(ns.max_cycles)
