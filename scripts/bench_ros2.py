"""Latency from scan in to TF out, and dropped scans, of `egm ros2 slam` over DDS.

Replays the Intel bag (scan + TF, with /clock) into the node at each rate and measures, for
every scan, the wall time from publishing it to receiving the map → odom transform the node
sends right after processing it (stamped with the scan). Dropped scans come from the node's
~/status. Run: `nice -n 10 python scripts/bench_ros2.py [--rates 1 10] [--section 120 600]`.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
BAG = ROOT.parent / "shared" / "datasets" / "intel" / "intel.bag"


def run(rate: float, start: float, section: float, domain: int, out: Path) -> dict:
    from diagnostic_msgs.msg import DiagnosticArray
    from egm_py.ros2 import harness, replay
    from egm_py.ros2.base import TF
    from tf2_msgs.msg import TFMessage

    messages, static = replay.load(BAG, ["/scan", "/tf"], start, section)
    env = harness.ros_env(domain)
    log = out / f"slam_x{rate:g}.log"
    node = harness.spawn("slam", {"use_sim_time": True}, env, log)
    try:
        with harness.Session("bench_ros2", domain) as s:
            tfs = s.listen(TFMessage, "/tf", TF)
            status = s.listen(DiagnosticArray, "/slam_gmapping/status", 10)
            player = replay.Player(s.node, messages, static, rate)
            if not player.wait_for_subscribers(["/scan", "/tf"], 30.0):
                raise RuntimeError("slam node did not subscribe: " + log.read_text())
            time.sleep(0.5)
            t0 = time.monotonic()
            player.play()
            wall = time.monotonic() - t0
            time.sleep(3.0)
            n_status = len(status)
            s.wait_until(lambda: len(status) > n_status, 10.0, "a fresh ~/status")
    finally:
        harness.stop(node)
    sent = {round(ts * 1e6): w for w, ts in player.sent["/scan"]}
    lat = []
    for w_recv, m in tfs:
        for tr in m.transforms:
            if tr.header.frame_id != "map":
                continue
            key = round((tr.header.stamp.sec + tr.header.stamp.nanosec * 1e-9) * 1e6)
            if key in sent:
                lat.append(w_recv - sent.pop(key))
    kv = {v.key: v.value for v in status[-1][1].status[0].values}
    lat_ms = np.asarray(lat) * 1e3
    return {
        "rate": rate,
        "section_s": section,
        "wall_s": wall,
        "scans_sent": len(player.sent["/scan"]),
        "scans_received": int(kv["scans_received"]),
        "scans_processed": int(kv["scans_processed"]),
        "scans_dropped_busy": int(kv["scans_dropped"]),
        "scans_without_tf": int(kv["scans_without_tf"]),
        "filter_updates": int(kv["updates"]),
        "scans_with_tf_out": len(lat),
        "latency_ms": {
            "median": float(np.median(lat_ms)),
            "p90": float(np.percentile(lat_ms, 90)),
            "p99": float(np.percentile(lat_ms, 99)),
            "max": float(lat_ms.max()),
        },
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--rates", type=float, nargs="+", default=[1.0, 10.0])
    ap.add_argument(
        "--section", type=float, nargs="+", default=[120.0, 600.0], help="s of bag per rate"
    )
    ap.add_argument("--start", type=float, default=0.0)
    ap.add_argument("--out", default=None, help="JSON results file")
    a = ap.parse_args()
    if not BAG.exists():
        print(f"{BAG} not found", file=sys.stderr)
        return 2
    sections = a.section if len(a.section) == len(a.rates) else a.section[:1] * len(a.rates)
    tmp = Path(tempfile.mkdtemp(prefix="bench_ros2_"))
    results = []
    for i, (rate, sec) in enumerate(zip(a.rates, sections, strict=True)):
        r = run(rate, a.start, sec, 1 + (os.getpid() + i) % 100, tmp)
        results.append(r)
        lat = r["latency_ms"]
        print(
            f"x{rate:g}: {r['section_s']:.0f} s of bag in {r['wall_s']:.1f} s | scans sent"
            f" {r['scans_sent']}, received {r['scans_received']}, processed"
            f" {r['scans_processed']}, dropped while busy {r['scans_dropped_busy']}, without"
            f" TF {r['scans_without_tf']}, filter updates {r['filter_updates']} | scan → TF"
            f" latency median {lat['median']:.1f} ms, p90 {lat['p90']:.1f}, p99"
            f" {lat['p99']:.1f}, max {lat['max']:.1f}",
            flush=True,
        )
    if a.out:
        Path(a.out).write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
