"""The numbers the paper prints, as data, so the report can set ours beside them.

Source: Mobile Robot Navigation with Enhanced 2D Mapping and Multi-Sensor Fusion, Sensors
25(8):2408 (2025), Tables 1–5 and the abstract (transcribed in the workspace's
shared/paper-tables.md). Its Tables 1–4 come from Gazebo worlds and Table 5 from a real
Tiago, none of which we have: compare in kind.

Per segment: (distance m, time s, goal reached). Segment S0 joins home and P0, S_i joins
P(i-1) and P_i (ten goals after home), as our tours do.
"""

from __future__ import annotations

SOURCE = (
    "Mobile Robot Navigation with Enhanced 2D Mapping and Multi-Sensor Fusion,"
    " Sensors 25(8):2408, 2025"
)

#: The paper's speed limits (Tables 2 and 4): linear m/s, angular rad/s.
SPEED_LIMITS = (0.15, 0.5)
#: Its battery rule (§4.2): per distance step, Δ% = Δd·0.01 and ΔV = Δd·0.01.
BATTERY_RULE = (0.01, 0.01)

_OK, _NO = True, False

#: Table 1: complex world, EGM, four setups; per segment S0…S9 (D, T, G).
TABLE1: dict[str, list[tuple[float, float, bool]]] = {
    "AS": [
        (6.0, 26.6, _OK),
        (4.8, 19.6, _OK),
        (5.1, 23.5, _OK),
        (6.4, 27.0, _OK),
        (4.8, 20.3, _OK),
        (4.0, 16.5, _OK),
        (6.5, 27.2, _OK),
        (5.6, 22.3, _OK),
        (4.5, 18.3, _OK),
        (4.1, 22.4, _OK),
    ],
    "FB_CL": [
        (5.9, 25.5, _OK),
        (4.6, 19.2, _OK),
        (5.1, 23.4, _OK),
        (6.1, 26.5, _OK),
        (5.9, 27.2, _OK),
        (3.9, 16.4, _OK),
        (7.4, 32.2, _OK),
        (5.5, 22.4, _OK),
        (5.1, 18.4, _OK),
        (5.5, 34.3, _OK),
    ],
    "LRFB_C": [
        (5.9, 36.0, _OK),
        (4.7, 19.4, _OK),
        (6.2, 28.7, _OK),
        (5.5, 18.9, _OK),
        (7.3, 22.3, _OK),
        (3.9, 24.3, _OK),
        (6.6, 34.3, _OK),
        (4.6, 22.4, _OK),
        (4.5, 26.4, _NO),
        (6.8, 42.3, _OK),
    ],
    "FB_L": [
        (6.5, 41.0, _OK),
        (7.0, 35.2, _NO),
        (6.1, 36.3, _OK),
        (5.1, 37.2, _NO),
        (6.1, 38.1, _NO),
        (5.0, 22.2, _OK),
        (7.1, 24.2, _NO),
        (6.1, 26.3, _NO),
        (5.1, 35.1, _OK),
        (5.1, 29.3, _NO),
    ],
}
#: Table 1's printed totals (D, T, goals %).
TABLE1_TOTALS = {
    "AS": (51.8, 223.7, 100),
    "FB_CL": (54.3, 245.5, 100),
    "LRFB_C": (56.0, 275.0, 90),
    "FB_L": (59.2, 325.0, 40),
}

#: Table 2: work efficiency per setup. Velocity: (limit, stable?).
TABLE2 = {
    "AS": {"charge_pct": 5.3, "voltage_pct": 2.6, "cpu_pct": 0.01, "v": (0.15, True)},
    "FB_CL": {"charge_pct": 5.5, "voltage_pct": 2.8, "cpu_pct": 0.09, "v": (0.15, True)},
    "LRFB_C": {"charge_pct": 4.67, "voltage_pct": 2.3, "cpu_pct": 0.19, "v": (0.15, False)},
    "FB_L": {"charge_pct": 6.2, "voltage_pct": 2.2, "cpu_pct": 0.57, "v": (0.15, False)},
}
for _k, _w in zip(TABLE2, (True, True, False, False), strict=True):
    TABLE2[_k]["w"] = (0.5, _w)

#: Table 3: three worlds, EGM vs RTAB-Map; per segment S0…S9 (D, T, G).
TABLE3: dict[tuple[str, str], list[tuple[float, float, bool]]] = {
    ("simple", "egm"): [
        (5.96, 24.92, _OK),
        (5.03, 19.93, _OK),
        (5.19, 24.10, _OK),
        (6.37, 26.74, _OK),
        (4.74, 20.84, _OK),
        (3.96, 16.60, _OK),
        (6.66, 27.50, _OK),
        (5.55, 22.43, _OK),
        (4.48, 18.63, _OK),
        (5.10, 28.34, _OK),
    ],
    ("simple", "rtabmap"): [
        (5.73, 27.78, _OK),
        (4.41, 18.22, _OK),
        (5.10, 22.93, _OK),
        (6.10, 25.42, _OK),
        (5.08, 60.04, _NO),
        (4.93, 36.40, _OK),
        (0.00, 14.06, _NO),
        (3.80, 15.90, _OK),
        (3.97, 16.52, _OK),
        (5.21, 27.37, _OK),
    ],
    ("moderate", "egm"): [
        (4.01, 23.06, _OK),
        (4.06, 19.71, _OK),
        (5.73, 26.22, _OK),
        (3.76, 17.42, _OK),
        (6.96, 28.44, _OK),
        (6.95, 28.32, _OK),
        (7.06, 26.80, _OK),
        (4.58, 18.15, _OK),
        (4.70, 18.20, _OK),
        (6.50, 32.51, _OK),
    ],
    ("moderate", "rtabmap"): [
        (3.74, 20.32, _OK),
        (4.21, 20.45, _OK),
        (4.87, 21.03, _OK),
        (4.24, 18.94, _OK),
        (7.41, 29.81, _OK),
        (8.01, 33.34, _NO),
        (7.28, 28.61, _OK),
        (3.80, 14.13, _OK),
        (4.64, 18.16, _OK),
        (5.18, 34.40, _OK),
    ],
    ("complex", "egm"): [
        (5.70, 30.08, _OK),
        (8.08, 39.06, _OK),
        (6.20, 23.73, _OK),
        (7.03, 28.62, _OK),
        (5.45, 22.72, _OK),
        (4.50, 20.14, _OK),
        (5.88, 20.74, _OK),
        (11.29, 41.64, _OK),
        (8.76, 35.44, _OK),
        (3.68, 25.12, _OK),
    ],
    ("complex", "rtabmap"): [
        (7.54, 38.67, _OK),
        (9.09, 47.39, _OK),
        (6.29, 23.60, _OK),
        (7.11, 28.92, _OK),
        (5.52, 23.04, _NO),
        (4.60, 20.43, _OK),
        (5.90, 20.73, _OK),
        (11.43, 42.16, _OK),
        (8.59, 31.95, _NO),
        (4.16, 42.33, _OK),
    ],
}
#: Table 3's "L" row: distance (m) and time (s) to localize from an unknown start.
TABLE3_L = {
    ("simple", "egm"): (0.0, 0.0),
    ("simple", "rtabmap"): (12.59, 63.01),
    ("moderate", "egm"): (0.0, 0.0),
    ("moderate", "rtabmap"): (3.14, 15.74),
    ("complex", "egm"): (0.0, 0.0),
    ("complex", "rtabmap"): (3.14, 15.78),
}
#: Table 3's printed totals (D, T, goals %).
TABLE3_TOTALS = {
    ("simple", "egm"): (53.04, 230.04, 100),
    ("simple", "rtabmap"): (56.92, 327.65, 80),
    ("moderate", "egm"): (54.31, 238.83, 100),
    ("moderate", "rtabmap"): (56.52, 254.93, 90),
    ("complex", "egm"): (66.65, 287.29, 100),
    ("complex", "rtabmap"): (73.37, 335.00, 80),
}

#: Table 4: work efficiency per world. Velocity: (limit, stable?).
TABLE4 = {
    ("simple", "egm"): {"charge_pct": 5.31, "voltage_pct": 2.65, "cpu_pct": 0.04},
    ("simple", "rtabmap"): {"charge_pct": 4.43, "voltage_pct": 2.22, "cpu_pct": 0.14},
    ("moderate", "egm"): {"charge_pct": 5.43, "voltage_pct": 2.72, "cpu_pct": 0.4},
    ("moderate", "rtabmap"): {"charge_pct": 5.34, "voltage_pct": 2.67, "cpu_pct": 0.84},
    ("complex", "egm"): {"charge_pct": 6.66, "voltage_pct": 3.33, "cpu_pct": 0.55},
    ("complex", "rtabmap"): {"charge_pct": 7.02, "voltage_pct": 3.51, "cpu_pct": 0.92},
}
_STABLE4 = {
    ("simple", "egm"): (True, True),
    ("simple", "rtabmap"): (True, False),
    ("moderate", "egm"): (True, True),
    ("moderate", "rtabmap"): (True, True),
    ("complex", "egm"): (True, True),
    ("complex", "rtabmap"): (False, True),
}
for _k, (_v, _w) in _STABLE4.items():
    TABLE4[_k]["v"] = (0.15, _v)
    TABLE4[_k]["w"] = (0.5, _w)

#: Table 5: the real Tiago's hexagon, 1000 particles, EGM vs GM. Planned lengths (m).
HEXAGON_PLANNED = (2.0, 2.5, 1.0, 1.5, 3.2, 3.8)
HEXAGON_SEGMENTS = ("P0→P1", "P1→P2", "P2→P3", "P3→P4", "P4→P5", "P5→P0")
#: Per segment, per mapper: (D m, T s, overlap %, average error m); every goal reached.
TABLE5: dict[str, list[tuple[float, float, float, float]]] = {
    "egm": [
        (2.10, 8.80, 48, 0.05),
        (2.65, 11.10, 68, 0.15),
        (1.10, 5.20, 67, 0.10),
        (1.65, 9.85, 71, 0.15),
        (3.45, 14.55, 75, 0.25),
        (4.00, 15.20, 78, 0.15),
    ],
    "gm": [
        (2.25, 9.50, 35, 0.06),
        (2.80, 12.61, 33, 0.30),
        (1.25, 6.5, 36, 0.20),
        (1.75, 10.55, 32, 0.35),
        (3.55, 15.37, 32, 0.37),
        (4.50, 16.37, 34, 0.28),
    ],
}
#: Table 5's printed totals: D, T, mean overlap %, cumulative error (m).
TABLE5_TOTALS = {"egm": (14.95, 64.70, 68.0, 0.85), "gm": (16.10, 70.90, 33.7, 1.56)}

#: The abstract's headline claims, as relative differences (negative = less).
HEADLINES = {
    "distance_vs_rtabmap": -0.08,
    "time_vs_rtabmap": -0.13,
    "goals_vs_rtabmap": +0.15,
    "distance_egm_vs_gm_robot": -0.03,
    "time_egm_vs_gm_robot": -0.09,
}


def segment_totals(segments: list[tuple]) -> tuple[float, float, float]:
    """(ΣD, ΣT, goals reached %) of per-segment (D, T, G) rows."""
    d = sum(s[0] for s in segments)
    t = sum(s[1] for s in segments)
    g = 100.0 * sum(bool(s[2]) for s in segments) / len(segments)
    return d, t, g
