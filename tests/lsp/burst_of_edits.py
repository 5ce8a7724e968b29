"""Measures `stlc lsp` under a burst of edits to a task with many errors.

Opens a task with N unknown-signal errors (60 000 by default), sends 20 edits 30 ms
apart, and reports how long until the diagnostics of the last version arrive, how many
times and how much the server published, and its peak memory (Linux).

    python tests/lsp/burst_of_edits.py .venv/bin/stlc [N]

Not a pytest test: before debouncing it took a minute (21 publishes of 60 003
diagnostics, 227 MB); now it takes seconds (one publish of 1 001, 0.2 MB).
"""

from __future__ import annotations

import json
import subprocess
import sys
import threading
import time

EDITS = 20


def main() -> None:
    stlc = sys.argv[1]
    n = int(sys.argv[2]) if len(sys.argv) > 2 else 60_000
    last = EDITS + 1
    text = (
        'task t {\n  env robosuite "Door"\n' + "".join(f"  spec s{i} = zz{i} < 1\n" for i in range(n)) + "}\n"
    )
    uri = "untitled:burst.task"
    p = subprocess.Popen(
        [stlc, "lsp"], stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL
    )
    assert p.stdin is not None and p.stdout is not None
    stdin, stdout = p.stdin, p.stdout

    def send(msg: dict) -> None:
        body = json.dumps(msg).encode()
        stdin.write(b"Content-Length: %d\r\n\r\n" % len(body) + body)
        stdin.flush()

    stats: dict = {"publishes": 0, "bytes": 0, "counts": set(), "last": None}
    done = threading.Event()

    def read() -> None:
        while True:
            length = None
            while True:
                line = stdout.readline()
                if not line:
                    return
                line = line.strip()
                if not line:
                    break
                if line.lower().startswith(b"content-length:"):
                    length = int(line.split(b":")[1])
            assert length is not None
            body = stdout.read(length)
            stats["bytes"] += length
            m = json.loads(body)
            if m.get("method") == "textDocument/publishDiagnostics":
                stats["publishes"] += 1
                stats["counts"].add(len(m["params"]["diagnostics"]))
                if m["params"].get("version") == last:
                    stats["last"] = time.monotonic()
                    done.set()

    threading.Thread(target=read, daemon=True).start()
    send({"jsonrpc": "2.0", "id": 1, "method": "initialize", "params": {"capabilities": {}}})
    send({"jsonrpc": "2.0", "method": "initialized", "params": {}})
    doc = {"uri": uri, "languageId": "stl-task", "version": 1, "text": text}
    send({"jsonrpc": "2.0", "method": "textDocument/didOpen", "params": {"textDocument": doc}})
    start = time.monotonic()
    for version in range(2, last + 1):
        # A space before the closing brace: the errors stay the same.
        at = {"line": n + 2, "character": 0}
        change = {"range": {"start": at, "end": at}, "text": " "}
        params = {"textDocument": {"uri": uri, "version": version}, "contentChanges": [change]}
        send({"jsonrpc": "2.0", "method": "textDocument/didChange", "params": params})
        time.sleep(0.03)
    got = done.wait(300)
    end = stats["last"] or time.monotonic()
    with open(f"/proc/{p.pid}/status") as f:
        peak = next(line for line in f if line.startswith("VmHWM")).split()[1]
    send({"jsonrpc": "2.0", "id": 2, "method": "shutdown"})
    send({"jsonrpc": "2.0", "method": "exit"})
    p.wait(30)
    report = {
        "errors": n,
        "seconds_from_first_edit_to_last_diagnostics": round(end - start, 2),
        "last_version_published": got,
        "publishes": stats["publishes"],
        "diagnostics_per_publish": sorted(stats["counts"]),
        "mb_sent": round(stats["bytes"] / 1e6, 1),
        "peak_rss_mb": round(int(peak) / 1024),
    }
    print(json.dumps(report))


if __name__ == "__main__":
    main()
