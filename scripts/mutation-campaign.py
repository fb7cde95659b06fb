#!/usr/bin/env python3
"""Mutation campaign: run the release binary over damaged inputs and report what broke.

Every importer (C3D, TRC, MOT, ANC, Nexus CSV, dynamometer CSV) gets mutated copies of real
files; MCAP files (imported and processed) get mutated copies run through `info`, `export`,
`process`, `report`, `validate grf` and `validate emg`. A mutation flips bytes, truncates the
file, sets a count or a record length to a huge value, or (text formats) puts a huge, negative
or non-finite number into a cell, or makes one line very wide.

A run is a failure when it
  * panics or aborts: exit 101 or 134, death by a signal, or "panicked" in stderr;
  * hangs: still running after the timeout (20 s by default; it is then killed);
  * takes too much memory: peak RSS (from wait4's rusage of the child) above FACTOR x the size
    of its input file, with a floor (64 MB by default) because a tiny input still needs the
    binary's own footprint;
  * fails without naming its input file in stderr ("unnamed error"; reported, not fatal).

Each run's mutation comes from a generator seeded by (seed, run index), so `--seed` repeats a
campaign exactly. Failing inputs are copied to `--failures` with a `.json` beside each giving
the command line to replay it.

Only the Python 3 standard library is used. Run it from the repository root after
`cargo build --release`, e.g.:

    nice python3 scripts/mutation-campaign.py --runs 10000 --seed 1

Figures are printed per command at the end and written to `<failures>/summary.json`.
"""

import argparse
import json
import os
import random
import re
import resource
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

MCAP_MAGIC = b"\x89MCAP0\r\n"
# GNU time, when installed, measures each run's own peak RSS (see run_one); without it the
# figure is wait4's, which includes this script's footprint.
GNU_TIME = "/usr/bin/time" if os.path.exists("/usr/bin/time") else None
MCAP_COMMANDS = ["info", "export", "process", "report", "validate grf", "validate emg"]


# ---------------------------------------------------------------------------------------------
# Inputs


def importer_inputs(repo: Path, data: Path):
    """(format, path) of the undamaged files each importer is fed."""
    found = []

    def add(fmt, p):
        if p.is_file():
            found.append((fmt, p))

    for p in sorted((repo / "sample_logs").glob("*.c3d")):
        add("c3d", p)
    for rel in [
        "c3d/vicon-pig/PiG_Calibration3_FF.c3d",
        "c3d/other-vendors/FP_Type3.c3d",
        "c3d/other-vendors/Optotrak.c3d",
        "c3d/other-vendors/FP_Type1.c3d",
        "c3d/other-vendors/read_NOTworking2.c3d",
        "gait/opensim-core/walking2.c3d",
        "c3d/vicon-pig/PiG_Calibration-FlatFoot-One.c3d",
    ]:
        add("c3d", data / rel)
    add("trc", data / "gait/gait2354/subject01_walk1.trc")
    add("trc", data / "gait/rajagopal/motion_capture_walk.trc")
    add("mot", data / "gait/gait2354/subject01_walk1_grf.mot")
    add("mot", data / "gait/gait2354/subject01_walk1_ik.mot")
    add("anc", data / "gait/rajagopal/emg_walk_raw.anc")
    add("nexus-csv", data / "nexus-csv/markers.csv")
    add("dynamometer-csv", repo / "tests/data/dynamometer_example.csv")
    return found


def run_quiet(cmd, cwd):
    r = subprocess.run(cmd, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, timeout=600)
    if r.returncode != 0:
        sys.exit(f"preparing inputs failed: {' '.join(map(str, cmd))}\n{r.stderr.decode(errors='replace')}")


def mcap_inputs(binary: Path, repo: Path, data: Path, work: Path):
    """Imported and processed MCAP files made from real recordings: (kind, path)."""
    sources = [
        ("pig", [repo / "sample_logs/PiG_Motion-FlatFoot-Full.c3d"]),
        ("walking2", [data / "gait/opensim-core/walking2.c3d"]),
        ("fptype3", [data / "c3d/other-vendors/FP_Type3.c3d"]),
        ("rajagopal", [data / "gait/rajagopal/motion_capture_walk.trc", data / "gait/rajagopal/grf_walk.mot",
                       data / "gait/rajagopal/emg_walk_raw.anc"]),
    ]
    out = []
    for name, files in sources:
        if not all(f.is_file() for f in files):
            continue
        raw = work / f"{name}.mcap"
        run_quiet([binary, "import", *files, "-o", raw], work)
        out.append(("imported", raw))
        proc = work / f"{name}.processed.mcap"
        run_quiet([binary, "process", raw, "-o", proc], work)
        out.append(("processed", proc))
    return out


def mcap_topics(binary: Path, path: Path):
    r = subprocess.run([binary, "info", "--json", path], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
    try:
        return [c["topic"] for c in json.loads(r.stdout)["channels"]]
    except (ValueError, KeyError):
        return ["/markers"]


# ---------------------------------------------------------------------------------------------
# Mutations

HUGE_U64 = [0xFFFF_FFFF_FFFF_FFFF, 0x7FFF_FFFF_FFFF_FFFF, 0x0000_0001_0000_0000, 0x0000_0000_FFFF_FFFF,
            0x0000_0000_7FFF_FFFF, 0x0000_0000_1000_0000]
HUGE_TEXT = ["1e300", "-1e300", "9.3e18", "1e9", "-1e9", "nan", "inf", "-inf", "18446744073709551615",
             "-0", "0", "1e-300", "4294967296"]


def flip_bytes(rng, b: bytearray):
    n = rng.choice([1, 1, 1, 2, 4, 16])
    where = []
    for _ in range(n):
        i = rng.randrange(len(b))
        b[i] ^= 1 << rng.randrange(8) if rng.random() < 0.7 else rng.randrange(1, 256)
        where.append(i)
    return f"flip {n} byte(s) at {where[:4]}"


def truncate(rng, b: bytearray):
    n = rng.randrange(len(b))
    del b[n:]
    return f"truncate to {n} bytes"


def set_u16(rng, b: bytearray):
    i = rng.randrange(max(1, len(b) - 2)) & ~1
    v = rng.choice([0xFFFF, 0x7FFF, 0x8000, 0xFFFE, 0x0000])
    b[i:i + 2] = struct.pack("<H", v)
    return f"u16 {v:#x} at {i}"


def mcap_record_offsets(b: bytes):
    """Offsets of the top-level records of an MCAP file (opcode byte), as far as they parse."""
    offs = []
    i = len(MCAP_MAGIC)
    while i + 9 <= len(b) - len(MCAP_MAGIC):
        (length,) = struct.unpack_from("<Q", b, i + 1)
        offs.append(i)
        if length > len(b):
            break
        i += 9 + length
    return offs


def mcap_huge_length(rng, b: bytearray):
    """Sets a record length, or a length/count field inside a record, to a huge value."""
    offs = mcap_record_offsets(bytes(b))
    if not offs:
        return set_u64_anywhere(rng, b)
    o = rng.choice(offs)
    v = rng.choice(HUGE_U64)
    if rng.random() < 0.5:
        b[o + 1:o + 9] = struct.pack("<Q", v)
        return f"record at {o} (opcode {b[o]:#x}): length {v:#x}"
    (length,) = struct.unpack_from("<Q", b, o + 1)
    body = o + 9
    span = max(1, min(length, len(b) - body - 8))
    at = body + rng.randrange(span)
    width = rng.choice([4, 8])
    b[at:at + width] = struct.pack("<Q", v)[:width] if width == 8 else struct.pack("<I", v & 0xFFFF_FFFF)
    return f"record at {o} (opcode {b[o]:#x}): field at {at} ({width} bytes) = {v:#x}"


def set_u64_anywhere(rng, b: bytearray):
    i = rng.randrange(max(1, len(b) - 8))
    v = rng.choice(HUGE_U64)
    b[i:i + 8] = struct.pack("<Q", v)
    return f"u64 {v:#x} at {i}"


def c3d_huge_count(rng, b: bytearray):
    """Sets a parameter value (a count such as ANALOG:USED or POINT:USED) or a header word huge."""
    names = [b"USED", b"FRAMES", b"RATE", b"LABELS", b"SCALE", b"OFFSET", b"DATA_START", b"CHANNEL", b"TYPE",
             b"CORNERS", b"ORIGIN", b"CAL_MATRIX"]
    name = rng.choice(names)
    hits = [m.start() for m in re.finditer(re.escape(name), bytes(b))]
    if not hits or rng.random() < 0.2:
        return set_u16(rng, b)
    at = rng.choice(hits) + len(name)
    # after the name: offset to next (2), type (1), dims count (1), dims..., data
    at += rng.choice([2, 3, 4, 5, 6])
    if at + 2 > len(b):
        return set_u16(rng, b)
    v = rng.choice([0xFFFF, 0x7FFF, 0xFFFE, 0x8000, 65534, 32768])
    b[at:at + 2] = struct.pack("<H", v)
    return f"{name.decode()}: u16 {v:#x} at {at}"


def text_number(rng, b: bytearray):
    """Replaces a number in a text file with a huge, negative or non-finite one."""
    text = bytes(b)
    nums = [m for m in re.finditer(rb"-?\d+(\.\d+)?(e-?\d+)?", text)]
    if not nums:
        return flip_bytes(rng, b)
    # Bias toward the last rows (the last time stamp) and the first column.
    if rng.random() < 0.3:
        m = nums[-rng.randrange(1, min(40, len(nums)) + 1)]
    else:
        m = rng.choice(nums)
    v = rng.choice(HUGE_TEXT).encode()
    b[m.start():m.end()] = v
    return f"number at {m.start()} -> {v.decode()}"


def text_last_time(rng, b: bytearray):
    """Sets the first field of the last data line (its time or frame) to a huge value."""
    lines = bytes(b).rstrip(b"\r\n").split(b"\n")
    if len(lines) < 2:
        return flip_bytes(rng, b)
    last = lines[-1]
    m = re.match(rb"\s*[^,\t\s]+", last)
    if not m:
        return flip_bytes(rng, b)
    v = rng.choice(["1e12", "1e300", "9.3e18", "inf", "nan", "-1e9", "4294967296"]).encode()
    lines[-1] = v + last[m.end():]
    b[:] = b"\n".join(lines) + b"\n"
    return f"last line's first field -> {v.decode()}"


def text_wide_line(rng, b: bytearray):
    """Makes one line very wide (its cells repeated), as a Nexus export of many columns would be."""
    lines = bytes(b).split(b"\n")
    if len(lines) < 3:
        return flip_bytes(rng, b)
    i = rng.randrange(len(lines))
    target = rng.choice([200_000, 2_000_000, 8_000_000])
    line = lines[i].rstrip(b"\r") or b"1.0,"
    reps = max(1, target // max(1, len(line)))
    sep = b"\t" if b"\t" in line else b","
    lines[i] = sep.join([line] * reps)
    b[:] = b"\n".join(lines)
    return f"line {i + 1} repeated {reps}x ({len(lines[i])} bytes)"


def text_shuffle(rng, b: bytearray):
    """Deletes or duplicates a line, or deletes a few characters."""
    lines = bytes(b).split(b"\n")
    i = rng.randrange(len(lines))
    r = rng.random()
    if r < 0.4:
        del lines[i]
        what = f"delete line {i + 1}"
    elif r < 0.7:
        lines.insert(i, lines[i])
        what = f"duplicate line {i + 1}"
    else:
        j = rng.randrange(len(b))
        n = rng.randrange(1, 20)
        del b[j:j + n]
        return f"delete {n} chars at {j}"
    b[:] = b"\n".join(lines)
    return what


def mutate(rng, fmt: str, data: bytes):
    b = bytearray(data)
    if fmt == "mcap":
        ops = [(flip_bytes, 4), (truncate, 2), (mcap_huge_length, 4), (set_u64_anywhere, 1)]
    elif fmt == "c3d":
        ops = [(flip_bytes, 3), (truncate, 2), (c3d_huge_count, 4), (set_u16, 1)]
    else:
        ops = [(flip_bytes, 2), (truncate, 1), (text_number, 3), (text_last_time, 2), (text_shuffle, 2)]
        if fmt in ("nexus-csv", "trc", "mot", "anc", "dynamometer-csv"):
            ops.append((text_wide_line, 1))
    total = sum(w for _, w in ops)
    pick = rng.randrange(total)
    for op, w in ops:
        if pick < w:
            break
        pick -= w
    what = op(rng, b)
    # Sometimes a second mutation on top of the first.
    if rng.random() < 0.15 and len(b) > 16:
        op2 = rng.choice([o for o, _ in ops if o is not truncate])
        what += "; " + op2(rng, b)
    if not b:
        b = bytearray(data[:1])
    return bytes(b), what


# ---------------------------------------------------------------------------------------------
# Running


class Result:
    __slots__ = ("code", "sig", "seconds", "maxrss", "stderr", "timeout")


def run_one(cmd, cwd, timeout, mem_cap):
    def limit():
        os.setsid()
        if mem_cap:
            resource.setrlimit(resource.RLIMIT_AS, (mem_cap, mem_cap))

    err = tempfile.TemporaryFile()
    rss_file = None
    if GNU_TIME:
        # The child of a fork keeps its parent's peak RSS in its own figure (Linux carries the
        # old memory's high-water mark across exec), so a run forked from this Python process
        # would be charged this process's tens of MB. GNU time is small: its child's figure is
        # the binary's own.
        fd, rss_file = tempfile.mkstemp(prefix="rss-", dir=cwd)
        os.close(fd)
        cmd = [GNU_TIME, "-q", "-f", "%M", "-o", rss_file, *cmd]
    t0 = time.monotonic()
    p = subprocess.Popen(cmd, cwd=cwd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=err,
                         preexec_fn=limit)
    res = Result()
    res.timeout = False
    delay = 0.002
    while True:
        pid, status, ru = os.wait4(p.pid, os.WNOHANG)
        if pid != 0:
            break
        if time.monotonic() - t0 > timeout:
            res.timeout = True
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            pid, status, ru = os.wait4(p.pid, 0)
            break
        time.sleep(delay)
        delay = min(delay * 1.5, 0.05)
    p.returncode = 0  # reaped by wait4 above; keep Popen from waiting again
    res.seconds = time.monotonic() - t0
    res.maxrss = ru.ru_maxrss * 1024  # KiB on Linux
    if os.WIFSIGNALED(status):
        res.sig, res.code = os.WTERMSIG(status), None
    else:
        res.sig, res.code = None, os.WEXITSTATUS(status)
    err.seek(0)
    res.stderr = err.read(64 * 1024).decode(errors="replace")
    err.close()
    if rss_file:
        text = Path(rss_file).read_text()
        os.unlink(rss_file)
        # GNU time reports a child killed by a signal as "Command terminated by signal N" and
        # passes on the exit status as its own (128 + N when the child died of a signal).
        m = re.search(r"terminated by signal (\d+)", text)
        if m:
            res.sig, res.code = int(m.group(1)), None
        elif res.code is not None and res.code > 128 and not res.timeout:
            res.sig, res.code = res.code - 128, None
        nums = re.findall(r"^(\d+)$", text, re.M)
        res.maxrss = int(nums[-1]) * 1024 if nums else res.maxrss
        if res.sig == signal.SIGABRT:
            res.code = 134
    return res


def classify(res, input_size, factor, floor):
    kinds = []
    if res.timeout:
        kinds.append("hang")
    elif res.sig is not None or res.code in (101, 134) or "panicked" in res.stderr:
        kinds.append("panic")
    if res.maxrss > max(floor, factor * input_size):
        kinds.append("memory")
    return kinds


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default="target/release/biomcap", help="the biomcap binary (release build)")
    ap.add_argument("--data", default="../shared/data", help="the shared recordings folder")
    ap.add_argument("--runs", type=int, default=300, help="number of runs in all (default 300)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--timeout", type=float, default=20.0, help="seconds per run before it counts as a hang")
    ap.add_argument("--mem-factor", type=float, default=20.0, help="peak RSS allowed, as a multiple of the input size")
    ap.add_argument("--mem-floor-mb", type=float, default=64.0, help="peak RSS always allowed (MB)")
    ap.add_argument("--mem-cap-mb", type=float, default=6144.0,
                    help="address-space limit per run (MB) so a runaway run cannot take the machine; 0 = none")
    ap.add_argument("--mcap-share", type=float, default=0.5, help="share of runs on mutated MCAP inputs")
    ap.add_argument("--failures", default="target/mutation-failures", help="folder for failing inputs and summary")
    ap.add_argument("--only", help="run only this command (e.g. 'import', 'info', 'validate grf')")
    args = ap.parse_args()

    repo = Path(__file__).resolve().parent.parent
    binary = Path(args.bin).resolve()
    data = Path(args.data).resolve()
    if not binary.is_file():
        sys.exit(f"{binary}: no such binary (run `cargo build --release` first)")
    fail_dir = Path(args.failures).resolve()
    fail_dir.mkdir(parents=True, exist_ok=True)
    floor = int(args.mem_floor_mb * 1e6)
    mem_cap = int(args.mem_cap_mb * 1e6) if args.mem_cap_mb > 0 else 0

    work = Path(tempfile.mkdtemp(prefix="biomcap-mutation-"))
    try:
        imp = importer_inputs(repo, data)
        mc = mcap_inputs(binary, repo, data, work)
        topics = {p: mcap_topics(binary, p) for _, p in mc}
        originals = {p: p.read_bytes() for _, p in imp}
        originals.update({p: p.read_bytes() for _, p in mc})
        print(f"inputs: {len(imp)} importer files, {len(mc)} MCAP files; seed {args.seed}; {args.runs} runs;"
              f" timeout {args.timeout} s; memory limit max({args.mem_floor_mb:g} MB,"
              f" {args.mem_factor:g} x input)", flush=True)

        stats = {}
        failures = []
        unnamed = {}
        started = time.monotonic()
        run = 0
        index = 0
        while run < args.runs:
            rng = random.Random(f"{args.seed}/{index}")
            index += 1
            on_mcap = rng.random() < args.mcap_share
            if on_mcap:
                kind, src = rng.choice(mc)
                fmt = "mcap"
                command = rng.choice(MCAP_COMMANDS)
            else:
                fmt, src = rng.choice(imp)
                kind, command = "source", "import"
            if args.only and command != args.only and not (args.only == "process" and command == "import"):
                continue
            mutated, what = mutate(rng, fmt, originals[src])
            case = work / f"case{index}"
            case.mkdir()
            ext = src.suffix
            inp = case / f"input{ext}"
            inp.write_bytes(mutated)
            plan = []
            if command == "import":
                plan.append(("import", [binary, "import", inp, "-o", case / "out.mcap"], inp))
            elif command == "info":
                flags = ["--json"] if rng.random() < 0.5 else []
                plan.append(("info", [binary, "info", *flags, inp], inp))
            elif command == "export":
                topic = rng.choice(topics[src])
                plan.append(("export", [binary, "export", inp, "--topic", topic, "-o", case / "out.csv"], inp))
            elif command == "process":
                plan.append(("process", [binary, "process", inp, "-o", case / "out.mcap"], inp))
            elif command == "report":
                plan.append(("report", [binary, "report", inp, "-o", case / "out.html"], inp))
            elif command == "validate grf":
                plan.append(("validate grf", [binary, "validate", "grf", "--json", inp], inp))
            elif command == "validate emg":
                plan.append(("validate emg", [binary, "validate", "emg", "--json", inp], inp))
            i = 0
            while i < len(plan) and run < args.runs:
                name, cmd, given = plan[i]
                i += 1
                label = name if name != "import" else f"import {fmt}"
                if name == "process" and kind == "source":
                    label = f"process (mutated {fmt})"
                size = given.stat().st_size
                res = run_one(cmd, case, args.timeout, mem_cap)
                run += 1
                s = stats.setdefault(label, {"runs": 0, "ok": 0, "errors": 0, "panics": 0, "hangs": 0,
                                             "memory": 0, "unnamed_errors": 0, "max_seconds": 0.0,
                                             "max_rss_mb": 0.0, "max_rss_ratio": 0.0})
                s["runs"] += 1
                s["max_seconds"] = max(s["max_seconds"], round(res.seconds, 2))
                s["max_rss_mb"] = max(s["max_rss_mb"], round(res.maxrss / 1e6, 1))
                s["max_rss_ratio"] = max(s["max_rss_ratio"], round(res.maxrss / max(1, size), 1))
                kinds = classify(res, size, args.mem_factor, floor)
                if res.code == 0 and not kinds:
                    s["ok"] += 1
                elif not kinds:
                    s["errors"] += 1
                    if str(given) not in res.stderr and given.name not in res.stderr:
                        s["unnamed_errors"] += 1
                        unnamed.setdefault(label, res.stderr.strip().splitlines()[-1:] or [""])
                for k in kinds:
                    s[{"panic": "panics", "hang": "hangs", "memory": "memory"}[k]] += 1
                if kinds:
                    tag = f"{'-'.join(kinds)}-{label.replace(' ', '_').replace('(', '').replace(')', '')}-{index}"
                    saved = fail_dir / f"{tag}{ext}"
                    shutil.copyfile(given, saved)
                    replay = [str(saved) if c == given else str(c) for c in cmd]
                    meta = {"kinds": kinds, "command": label, "source": str(src), "mutation": what,
                            "seed": args.seed, "index": index - 1, "exit": res.code, "signal": res.sig,
                            "seconds": round(res.seconds, 2), "max_rss_mb": round(res.maxrss / 1e6, 1),
                            "input_bytes": size, "replay": replay, "stderr": res.stderr[-2000:]}
                    (fail_dir / f"{tag}.json").write_text(json.dumps(meta, indent=1))
                    failures.append(meta)
                    print(f"  {kinds} {label}: {what} ({src.name}) -> exit {res.code} sig {res.sig}"
                          f" {res.seconds:.1f} s {res.maxrss / 1e6:.0f} MB :: "
                          f"{(res.stderr.strip().splitlines() or [''])[-1][:160]}", flush=True)
                # A C3D (or other source) that imported is processed too: loading a damaged
                # session is where counts taken from the file are used.
                if name == "import" and res.code == 0 and not kinds and (case / "out.mcap").is_file():
                    if rng.random() < 0.5:
                        plan.append(("process", [binary, "process", case / "out.mcap", "-o",
                                                 case / "derived.mcap"], case / "out.mcap"))
            shutil.rmtree(case, ignore_errors=True)
            if run % 500 == 0 or run == args.runs:
                el = time.monotonic() - started
                print(f"[{run}/{args.runs} runs, {el:.0f} s, {len(failures)} failures]", flush=True)

        total = {k: sum(s[k] for s in stats.values()) for k in
                 ["runs", "ok", "errors", "panics", "hangs", "memory", "unnamed_errors"]}
        print()
        head = f"{'command':<24}{'runs':>7}{'ok':>7}{'errors':>8}{'panics':>8}{'hangs':>7}{'memory':>8}" \
               f"{'unnamed':>9}{'max s':>8}{'max MB':>8}{'max xin':>9}"
        print(head)
        for label in sorted(stats):
            s = stats[label]
            print(f"{label:<24}{s['runs']:>7}{s['ok']:>7}{s['errors']:>8}{s['panics']:>8}{s['hangs']:>7}"
                  f"{s['memory']:>8}{s['unnamed_errors']:>9}{s['max_seconds']:>8}{s['max_rss_mb']:>8}"
                  f"{s['max_rss_ratio']:>9}")
        print(f"{'total':<24}{total['runs']:>7}{total['ok']:>7}{total['errors']:>8}{total['panics']:>8}"
              f"{total['hangs']:>7}{total['memory']:>8}{total['unnamed_errors']:>9}")
        print(f"elapsed {time.monotonic() - started:.0f} s; failing inputs in {fail_dir}")
        for label, line in unnamed.items():
            print(f"  unnamed error example ({label}): {line[0][:200]}")
        (fail_dir / "summary.json").write_text(json.dumps(
            {"seed": args.seed, "runs": args.runs, "timeout_s": args.timeout, "mem_factor": args.mem_factor,
             "mem_floor_mb": args.mem_floor_mb, "per_command": stats, "total": total,
             "failures": len(failures)}, indent=1))
        return 1 if total["panics"] or total["hangs"] or total["memory"] else 0
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
