#!/usr/bin/env python3
"""How long `motionhub run` takes to stop on SIGTERM with N idle UDP trackers.

Starts the hub on a config of N mmh-osc trackers (each on its own free loopback port, no
sender: every tracker sits in its receive wait) and one mmh-osc output, waits for the
"running" log line plus a settle time, sends SIGTERM and measures until the process has
exited. Repeats and prints each run and the median.

  bench/hub/stop_bench.py [--binary build/motionhub] [--trackers 16] [--runs 5] [--with-http]
                          [--timeout 60]

--trackers 100 is the scale target of issue 11 (<= 200 ms). A hub that has not exited
--timeout seconds after SIGTERM is killed and the run is reported as failed. The load
average is printed with each run: the machine is shared.

Not a test: the figure depends on the machine (see docs/PERFORMANCE.md).
"""
import argparse
import os
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time


def free_udp_ports(n):
    socks, ports = [], []
    for _ in range(n):
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.bind(("127.0.0.1", 0))
        socks.append(s)
        ports.append(s.getsockname()[1])
    for s in socks:
        s.close()
    return ports


def config(n):
    out = ['[[output]]\ntype = "mmh-osc"\nhost = "127.0.0.1"\nport = %d\n' % free_udp_ports(1)[0]]
    for i, port in enumerate(free_udp_ports(n)):
        out.append('[[tracker]]\nid = %d\ntype = "mmh-osc"\nhost = "127.0.0.1"\nport = %d\n' % (i + 1, port))
    return "\n".join(out)


def free_tcp_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def loadavg():
    with open("/proc/loadavg") as f:
        return f.read().split()[0]


def one_run(binary, n, settle_s, with_http, timeout_s):
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "stop.toml")
        with open(path, "w") as f:
            f.write(config(n))
        http = "127.0.0.1:%d" % free_tcp_port() if with_http else "off"
        p = subprocess.Popen([binary, "run", path, "--quiet", "--http", http], stderr=subprocess.PIPE,
                             stdout=subprocess.DEVNULL, text=True)
        for line in p.stderr:
            if "] running " in line:
                break
        else:
            raise SystemExit("motionhub exited before running (exit %s)" % p.wait())
        time.sleep(settle_s)  # every tracker is in its idle receive wait
        t0 = time.monotonic()
        p.send_signal(signal.SIGTERM)
        # Drain the stop log lines on a thread so the hub never blocks on the pipe, and
        # wait for the exit with a timeout.
        drain = threading.Thread(target=p.stderr.read, daemon=True)
        drain.start()
        try:
            code = p.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
            raise SystemExit("motionhub did not exit within %.0f s of SIGTERM (killed)" % timeout_s)
        dt = time.monotonic() - t0
        drain.join(timeout=5)
        if code != 0:
            raise SystemExit("motionhub exited with %d" % code)
        return dt


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--binary", default=os.path.join(os.path.dirname(__file__), "..", "..", "build", "motionhub"))
    ap.add_argument("--trackers", type=int, default=16)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--settle", type=float, default=0.5, help="seconds between 'running' and SIGTERM")
    ap.add_argument("--with-http", action="store_true", help="also run the control server (default: --http off)")
    ap.add_argument("--timeout", type=float, default=60, help="seconds to wait for the exit after SIGTERM")
    a = ap.parse_args()
    print("command: `%s`" % " ".join(sys.argv))
    print("binary: %s" % os.path.abspath(a.binary))
    times = []
    for i in range(a.runs):
        load = loadavg()
        dt = one_run(a.binary, a.trackers, a.settle, a.with_http, a.timeout)
        times.append(dt)
        print("run %d: %.1f ms (load average %s)" % (i + 1, dt * 1e3, load), flush=True)
    print("%d idle mmh-osc trackers%s: SIGTERM to exit median %.1f ms (min %.1f, max %.1f) over %d runs, load average %s"
          % (a.trackers, " + control server" if a.with_http else "", statistics.median(times) * 1e3, min(times) * 1e3,
             max(times) * 1e3, a.runs, loadavg()))


if __name__ == "__main__":
    sys.exit(main())
