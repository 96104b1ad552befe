#!/usr/bin/env python3
"""The slow-client attack of issue 20, measured (bench/server_bench.sh runs it).

320 hostile connections from 127.0.0.2-127.0.0.9 (idle, half a header, a body
trickled one byte per half second, 64 pipelined requests never read) against
an atlasd with its default limits, while a lawful client on 127.0.0.1 sends a
health check (a new connection each) and an authenticated query (one
keep-alive connection) every 50 ms. Prints one Markdown row: p50, p99 and
max latency of each, and the lawful requests that failed.

  bench/slow_clients.py BUILD_DIR [SECONDS]
"""
import os
import selectors
import socket
import subprocess
import sys
import tempfile
import threading
import time

build = sys.argv[1] if len(sys.argv) > 1 else "build"
seconds = float(sys.argv[2]) if len(sys.argv) > 2 else 20.0
work = tempfile.mkdtemp(prefix="ta-slow-clients-")
db = os.path.join(work, "atlas.db")
token = subprocess.run([f"{build}/tools/atlas", "token", "create", "--db", db, "--role",
                        "operator", "--name", "bench-ops"], check=True, capture_output=True,
                       text=True).stdout.strip()
server = subprocess.Popen([f"{build}/server/atlasd", "--db", db, "--listen", "127.0.0.1:0",
                           "--log-level", "error"], stdout=subprocess.PIPE, text=True)
port = int(server.stdout.readline().rsplit(":", 1)[1])

OPENINGS = {
    "idle": b"",
    "partial": b"GET /healthz HTTP/1.1\r\nHost: a\r\nX-Slow: ",
    "slow_body": b"POST /v1/elevation HTTP/1.1\r\nHost: a\r\nContent-Type: application/json\r\n"
                 b"Content-Length: 1000000\r\n\r\n{",
    "slow_public_body": b"GET /healthz HTTP/1.1\r\nHost: a\r\nContent-Length: 1000000\r\n\r\n",
    "non_reading": b"GET /openapi.json HTTP/1.1\r\nHost: a\r\n\r\n" * 64,
}
stop = threading.Event()


def swarm():
    kinds = list(OPENINGS)
    attackers = [{"kind": kinds[i % 5], "source": f"127.0.0.{a}", "sock": None, "next": 0.0}
                 for a in range(2, 10) for i in range(40)]
    sel = selectors.DefaultSelector()
    while not stop.is_set():
        now = time.monotonic()
        for a in attackers:
            if a["sock"] is None and now >= a["next"]:
                s = socket.socket()
                if a["kind"] == "non_reading":
                    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 2048)
                s.bind((a["source"], 0))
                try:
                    s.connect(("127.0.0.1", port))
                except OSError:
                    s.close()
                    a["next"] = now + 0.25
                    continue
                s.setblocking(False)
                try:
                    s.send(OPENINGS[a["kind"]])
                except OSError:
                    pass
                a["sock"], a["next"] = s, now + 0.5
                if a["kind"] != "non_reading":
                    sel.register(s, selectors.EVENT_READ, a)
            elif a["sock"] is not None and a["kind"] not in ("idle", "non_reading") \
                    and now >= a["next"]:
                try:
                    a["sock"].send(b"x")
                except OSError:
                    pass
                a["next"] = now + 0.5
        for key, _ in sel.select(timeout=0.01):
            a = key.data
            try:
                data = a["sock"].recv(65536)
            except OSError:
                data = b""
            if not data:
                sel.unregister(a["sock"])
                a["sock"].close()
                a["sock"], a["next"] = None, time.monotonic() + 0.25
    for a in attackers:
        if a["sock"] is not None:
            a["sock"].close()


def answer(sock):
    """Status of the next answer, its body read whole; 0 on a close or 2 s."""
    sock.settimeout(2.0)
    data = b""
    while b"\r\n\r\n" not in data:
        chunk = sock.recv(65536)
        if not chunk:
            return 0
        data += chunk
    head, _, body = data.partition(b"\r\n\r\n")
    length = 0
    for line in head.split(b"\r\n"):
        if line.lower().startswith(b"content-length:"):
            length = int(line.split(b":")[1])
    while len(body) < length:
        chunk = sock.recv(65536)
        if not chunk:
            return 0
        body += chunk
    return int(head[9:12])


attack = threading.Thread(target=swarm)
attack.start()
time.sleep(1.5)
health_ms, query_ms, failures = [], [], 0
query = None
end = time.monotonic() + seconds
tick = time.monotonic()
while time.monotonic() < end:
    time.sleep(max(0.0, tick - time.monotonic()))
    tick += 0.05
    t0 = time.monotonic()
    try:
        with socket.create_connection(("127.0.0.1", port), source_address=("127.0.0.1", 0)) as h:
            h.sendall(b"GET /healthz HTTP/1.1\r\nHost: a\r\nConnection: close\r\n\r\n")
            failures += answer(h) != 200
    except OSError:
        failures += 1
    health_ms.append((time.monotonic() - t0) * 1e3)
    t0 = time.monotonic()
    try:
        if query is None:
            query = socket.create_connection(("127.0.0.1", port))
        query.sendall(b"GET /v1/atlas HTTP/1.1\r\nHost: a\r\nAuthorization: Bearer "
                      + token.encode() + b"\r\n\r\n")
        if answer(query) != 200:
            failures += 1
            query.close()
            query = None
    except OSError:
        failures += 1
        query = None
    query_ms.append((time.monotonic() - t0) * 1e3)
stop.set()
attack.join()
server.terminate()
server.wait()


def pct(values, p):
    values = sorted(values)
    return values[min(len(values) - 1, int(p / 100 * len(values)))]


print("| lawful request | n | p50 ms | p99 ms | max ms | failed |")
print("| --- | ---: | ---: | ---: | ---: | ---: |")
for name, values in (("health check, new connection", health_ms),
                     ("authenticated query, keep-alive", query_ms)):
    print(f"| {name} | {len(values)} | {pct(values, 50):.1f} | {pct(values, 99):.1f} | "
          f"{max(values):.1f} | |")
print(f"| (both) | {len(health_ms) + len(query_ms)} | | | | {failures} |")
