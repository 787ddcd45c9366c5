#!/usr/bin/env python3
"""The service manager's side of sd_notify(3) for the clean-root test: binds a datagram socket
at PATH and appends every message the daemon sends (READY=1, WATCHDOG=1, STATUS=, STOPPING=1)
to LOG, one message per line (newlines inside a message become '|'), until killed."""
import os
import socket
import sys

path, log = sys.argv[1], sys.argv[2]
if os.path.exists(path):
    os.unlink(path)
s = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
s.bind(path)
os.chmod(path, 0o666)  # the daemon runs as facemorph, as systemd's notify socket allows it
with open(log, "a", buffering=1) as out:
    while True:
        out.write(s.recv(4096).decode(errors="replace").replace("\n", "|") + "\n")
