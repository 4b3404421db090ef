"""Runs `egm mission` seeds one after another and writes one CSV row per navigation leg
(distance, shortest collision-free path, true distance, time, replans, recoveries,
collisions, reached), then prints the per-seed ratio to the shortest path and its median.

    nice -n 10 python scripts/nav_seeds.py --scenario complex --setup AS --seeds 0-29 \
        --out /tmp/nav_as.csv

`--set dwa.robot_radius=0.3` (repeatable) changes one field of the navigator's config
(`Mission.navigator_config`), for measuring a margin before changing its default, in both
phases or (`--set-phase`) in one of them;
`--slam linear_update=0.5` one field of the mapping phase's SLAM config."""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from egm_py.mission import Mission, MissionConfig


def _seeds(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        if "-" in part:
            a, b = part.split("-")
            out.extend(range(int(a), int(b) + 1))
        else:
            out.append(int(part))
    return out


def _set(cfg: dict, key: str, value) -> None:
    *path, last = key.split(".")
    for k in path:
        cfg = cfg.setdefault(k, {})
    cfg[last] = value


class _Tuned(Mission):
    def __init__(self, config, overrides, phase="both", **kw):
        super().__init__(config, **kw)
        self.overrides = overrides
        self.phase = phase

    def navigator_config(self, world, clear_static):
        cfg = super().navigator_config(world, clear_static)
        # The navigation phase is the one whose static layer is a saved map.
        phase = "navigation" if clear_static else "mapping"
        if self.phase in ("both", phase):
            for k, v in self.overrides:
                _set(cfg, k, v)
        return cfg


def _true_length(truth: np.ndarray, t0: float, t1: float) -> float:
    sel = truth[(truth[:, 0] >= t0) & (truth[:, 0] <= t1)]
    return float(np.hypot(*np.diff(sel[:, 1:3], axis=0).T).sum()) if len(sel) > 1 else 0.0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scenario", default="complex")
    p.add_argument("--setup", default="AS")
    p.add_argument("--mapper", default="egm")
    p.add_argument("--seeds", default="0-4", help="e.g. 0-29 or 1,4,7")
    p.add_argument("--set", action="append", default=[], help="navigator field=JSON value")
    p.add_argument(
        "--set-phase",
        choices=("both", "mapping", "navigation"),
        default="both",
        help="the phase whose navigator --set changes",
    )
    p.add_argument(
        "--slam", action="append", default=[], help="SLAM config field=JSON value (mapping)"
    )
    p.add_argument(
        "--mission",
        action="append",
        default=[],
        help="MissionConfig field=JSON value, e.g. low_layer=true",
    )
    p.add_argument("--out", required=True, help="CSV, one row per navigation leg")
    p.add_argument(
        "--traj", default=None, help="also save each seed's true and estimated path (npz) here"
    )
    p.add_argument(
        "--maps",
        default=None,
        help="reuse the phase-1 map of each seed from DIR/seedS/map.yaml (mapping it there"
        " first when absent): isolates a navigation change from the map it would have built",
    )
    a = p.parse_args(argv)
    overrides = []
    for item in a.set:
        k, v = item.split("=", 1)
        overrides.append((k, json.loads(v)))
    slam_config: dict = {}
    for item in a.slam:
        k, v = item.split("=", 1)
        _set(slam_config, k, json.loads(v))
    mission_fields = {}
    known = {f.name for f in dataclasses.fields(MissionConfig)}
    for item in a.mission:
        k, v = item.split("=", 1)
        if k not in known:
            p.error(f"--mission {k}: not a MissionConfig field")
        mission_fields[k] = json.loads(v)
    fields = [
        "seed",
        "leg",
        "name",
        "distance",
        "shortest",
        "true_distance",
        "time",
        "reached",
        "end",
        "collisions",
        "struck",
        "replans",
        "recoveries",
        "loc_error_mean",
        "final_error",
        "contacts",
    ]
    per_seed = []
    with open(a.out, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        for seed in _seeds(a.seeds):
            t = time.process_time()
            cfg = MissionConfig(
                scenario=a.scenario,
                setup=a.setup,
                mapper=a.mapper,
                seed=seed,
                slam_config=slam_config or None,
                **mission_fields,
            )
            if a.maps:
                mdir = Path(a.maps) / f"seed{seed}"
                m = _Tuned(cfg, overrides, a.set_phase, out=mdir)
                mapping = None
                if (mdir / "map.yaml").exists():
                    m.map_yaml = mdir / "map.yaml"
                else:
                    mapping = m.run_mapping()
                nav = m.run_navigation()
            else:
                mapping, nav = _Tuned(cfg, overrides, a.set_phase).run()
            slam_err = mapping.totals()["loc_error_mean"] if mapping else math.nan
            if a.traj:
                Path(a.traj).mkdir(parents=True, exist_ok=True)
                ends = np.cumsum([s.time for s in nav.segments])
                np.savez(
                    Path(a.traj) / f"seed{seed}.npz",
                    truth=nav.truth,
                    estimate=nav.estimate,
                    ends=ends,
                )
            t0 = 0.0
            for s in nav.segments:
                t1 = t0 + s.time
                w.writerow(
                    {
                        "seed": seed,
                        "leg": s.index,
                        "name": s.name,
                        "distance": round(s.distance, 3),
                        "shortest": round(s.shortest, 3),
                        "true_distance": round(_true_length(nav.truth, t0, t1), 3),
                        "time": round(s.time, 1),
                        "reached": int(s.reached),
                        "end": s.end,
                        "collisions": s.collisions,
                        "struck": s.struck,
                        "replans": s.replans,
                        "recoveries": s.recoveries,
                        "loc_error_mean": round(s.loc_error_mean, 4),
                        "final_error": round(s.final_error, 3),
                        "contacts": "; ".join(str(c) for c in s.contacts),
                    }
                )
                t0 = t1
            f.flush()
            tot = nav.totals()
            ratio = tot["distance"] / tot["shortest"]
            per_seed.append(ratio)
            print(
                f"seed {seed}: {tot['distance']:.2f} / {tot['shortest']:.2f} m = {ratio:+.3f}"
                f" ({(ratio - 1) * 100:+.1f}%), goals {tot['reached']}/{tot['goals']},"
                f" collisions {tot['collisions']}, loc {tot['loc_error_mean']:.3f} m"
                f" (mapping {slam_err:.3f} m)"
                f" [{time.process_time() - t:.0f} s CPU]",
                flush=True,
            )
    if per_seed:
        med = statistics.median(per_seed)
        print(
            f"median {(med - 1) * 100:+.1f}% ({(min(per_seed) - 1) * 100:+.1f}"
            f"…{(max(per_seed) - 1) * 100:+.1f}) over {len(per_seed)} seeds"
        )
    return 0 if all(math.isfinite(r) for r in per_seed) else 1


if __name__ == "__main__":
    sys.exit(main())
