"""The bag/MCAP front doors' mutation fuzzer (issue 15): ROS 1 bags, bare ROS 2 MCAP files
and ROS 2 bag folders (metadata.yaml + MCAP storage), built from the synthetic drive,
are mutated (bit flips, byte replacement, insertion, deletion, duplication, truncation)
and opened with `egm_py.open_log`. Every input must either read or raise an `Exception`
(never a BaseException such as pyo3's PanicException, never a hang: an alarm fires after
`--hang` seconds).

    python scripts/fuzz_bags.py --inputs 100000          # the long run (prints counts)
    python scripts/fuzz_bags.py --inputs 300 --doors mcap  # a short one

Exit status 1 when any input panicked or hung; the inputs are saved under --findings.
"""

from __future__ import annotations

import argparse
import random
import shutil
import signal
import sys
import tempfile
import time
from pathlib import Path


class Hang(BaseException):
    pass


def _alarm(signum, frame):
    raise Hang


def _items(n: int = 12):
    from egm_py import synthetic_drive
    from egm_py.export import Ros2Messages

    log, _ = synthetic_drive(0)
    msgs = Ros2Messages()
    # Every 8th beam: small messages, fast inputs.
    return msgs, msgs.log_items(log, n, beam_stride=8, range_limits=(0.0, 30.0))


def seed_mcap(d: Path) -> Path:
    from egm_py.export import Ros2McapWriter

    _, items = _items()
    p = d / "seed.mcap"
    with Ros2McapWriter(p) as w:
        for topic, t, msg in items:
            w.write(topic, t, msg)
    return p


def seed_ros1(d: Path) -> Path:
    from egm_py.export import TOPICS
    from rosbags.rosbag1 import Writer

    msgs, items = _items()
    p = d / "seed.bag"
    with Writer(p) as w:
        conns = {t: w.add_connection(t, TOPICS[t], typestore=msgs.ts) for t in ("/scan", "/odom")}
        for topic, t, msg in items:
            w.write(conns[topic], int(t * 1e9), msgs.ts.serialize_ros1(msg, msg.__msgtype__))
    return p


def seed_ros2(d: Path) -> Path:
    from egm_py.export import TOPICS
    from rosbags.rosbag2 import StoragePlugin, Writer

    msgs, items = _items()
    p = d / "seed_ros2"
    with Writer(p, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {t: w.add_connection(t, TOPICS[t], typestore=msgs.ts) for t in ("/scan", "/odom")}
        for topic, t, msg in items:
            w.write(conns[topic], int(t * 1e9), msgs.serialize(msg))
    return p


def mutate(b: bytes, rng: random.Random) -> bytes:
    v = bytearray(b)
    for _ in range(rng.randint(1, 4)):
        n = len(v)
        op = rng.randrange(7)
        if op == 0 and n:
            i = rng.randrange(n)
            v[i] ^= 1 << rng.randrange(8)
        elif op == 1 and n:
            v[rng.randrange(n)] = rng.randrange(256)
        elif op == 2:
            i = rng.randrange(n + 1)
            v[i:i] = bytes(rng.choice([0, 0xFF, 0x7F, 0x80, 1]) for _ in range(rng.randint(1, 8)))
        elif op == 3 and n:
            a = rng.randrange(n)
            del v[a : a + rng.randint(1, 64)]
        elif op == 4 and n:
            a = rng.randrange(n)
            chunk = v[a : a + rng.randint(1, 256)]
            at = rng.randrange(len(v) + 1)
            v[at:at] = chunk
        elif op == 5 and n:
            del v[rng.randrange(n) :]
        elif n >= 4:
            # An integer field set to an edge value (lengths, counts, offsets).
            i = rng.randrange(n - 3)
            v[i : i + 4] = rng.choice([0, 1, 0x7FFFFFFF, 0xFFFFFFFF, 0x80000000]).to_bytes(
                4, "little"
            )
    return bytes(v)


def run(door: str, inputs: int, seed: int, hang: float, work: Path, findings: Path) -> dict:
    from egm_py import open_log

    make = {"ros1": seed_ros1, "mcap": seed_mcap, "ros2": seed_ros2}[door]
    base = make(work)
    if door == "ros2":
        target_name = next(p.name for p in base.iterdir() if p.suffix == ".mcap")
        files = {"metadata.yaml": (base / "metadata.yaml").read_bytes()}
        files[target_name] = (base / target_name).read_bytes()
    else:
        files = {base.name: base.read_bytes()}
    rng = random.Random(seed)
    counts = {"door": door, "inputs": 0, "read": 0, "errors": 0, "panics": 0, "hangs": 0}
    kinds: dict[str, int] = {}
    slowest = 0.0
    case = work / f"case_{door}"
    for i in range(inputs):
        shutil.rmtree(case, ignore_errors=True)
        case.mkdir()
        # Mutate one file of the input (for a bag folder: the metadata or the storage).
        name = rng.choice(sorted(files))
        for k, data in files.items():
            (case / k).write_bytes(mutate(data, rng) if k == name and i > 0 else data)
        path = case if door == "ros2" else case / base.name
        t0 = time.perf_counter()
        signal.setitimer(signal.ITIMER_REAL, hang)
        try:
            open_log(path)
            counts["read"] += 1
        except Hang:
            counts["hangs"] += 1
            _save(findings, door, i, case)
        except Exception as e:  # noqa: BLE001 - every Exception is a clean rejection
            counts["errors"] += 1
            kinds[type(e).__name__] = kinds.get(type(e).__name__, 0) + 1
        except BaseException as e:  # PanicException and the like
            counts["panics"] += 1
            print(f"  {door} input {i}: {type(e).__name__}: {e}", file=sys.stderr)
            _save(findings, door, i, case)
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
        slowest = max(slowest, time.perf_counter() - t0)
        counts["inputs"] += 1
    counts["slowest_ms"] = round(slowest * 1e3, 1)
    counts["error_kinds"] = kinds
    return counts


def _save(findings: Path, door: str, i: int, case: Path) -> None:
    dst = findings / f"{door}-{i}"
    shutil.rmtree(dst, ignore_errors=True)
    shutil.copytree(case, dst)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--inputs", type=int, default=100_000, help="inputs per front door")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--doors", nargs="+", default=["ros1", "mcap", "ros2"])
    ap.add_argument("--hang", type=float, default=10.0, help="seconds before an input hangs")
    ap.add_argument("--findings", default="target/fuzz-findings/bags")
    args = ap.parse_args(argv)
    signal.signal(signal.SIGALRM, _alarm)
    shm = Path("/dev/shm")
    work = Path(tempfile.mkdtemp(prefix="egm-fuzz-", dir=shm if shm.is_dir() else None))
    bad = 0
    try:
        for door in args.doors:
            t0 = time.perf_counter()
            c = run(door, args.inputs, args.seed, args.hang, work, Path(args.findings))
            c["wall_s"] = round(time.perf_counter() - t0, 1)
            print(c, flush=True)
            bad += c["panics"] + c["hangs"]
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
