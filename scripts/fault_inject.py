#!/usr/bin/env python3
"""Fault injection for `owtbuild run`: kills a run (SIGKILL and SIGTERM, alternating) at many
points in time and checks the promises of docs/guarantees.md:

  * after the kill, the output folder is either exactly the previous complete output (same files,
    same bytes) or a complete new one (the file list of a finished run, with its report.json);
    never a mix, never missing when there was one;
  * after SIGTERM nothing of the killed run is left (no staging folder, temporary or lock file);
  * the next run succeeds (exit 0) and leaves no debris, also after SIGKILL.

The two alternating parameter sets (A and B) differ in --texel, so the report of each run says
which one wrote the folder.

Usage: scripts/fault_inject.py [--binary build/apps/owtbuild/owtbuild] [--input data/samples/tiny-1/production]
                               [--points 24] [--extra "--voxel 0.1"]
Exit code 0 when every check held, 1 otherwise (each failure is printed).
"""
import argparse
import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def snapshot(folder):
    """{relative path: sha256} of every file below folder."""
    out = {}
    for base, _dirs, files in os.walk(folder):
        for f in files:
            p = os.path.join(base, f)
            with open(p, "rb") as fh:
                out[os.path.relpath(p, folder)] = hashlib.sha256(fh.read()).hexdigest()
    return out


def debris(parent):
    """owtbuild leftovers in parent (staging, temporaries, lock files), recursively."""
    found = []
    for base, dirs, files in os.walk(parent):
        for n in dirs + files:
            if ".owt-" in n or n.startswith(".staging"):
                found.append(os.path.join(base, n))
    return found


def texel_of(folder):
    try:
        with open(os.path.join(folder, "report.json")) as fh:
            p = json.load(fh)["parameters"]
        return p["texture"]["texel"] if "texture" in p else p["texel"]
    except (OSError, ValueError, KeyError):
        return None


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--binary", default=os.path.join(ROOT, "build/apps/owtbuild/owtbuild"))
    ap.add_argument("--input", default=os.path.join(ROOT, "data/samples/tiny-1/production"))
    ap.add_argument("--points", type=int, default=24, help="kill points (alternating SIGKILL / SIGTERM)")
    ap.add_argument("--extra", default="", help="extra flags for every run, e.g. '--voxel 0.1'")
    args = ap.parse_args()

    work = tempfile.mkdtemp(prefix="owt_fault_")
    out = os.path.join(work, "out")
    params = {"A": ["--texel", "0.03"], "B": ["--texel", "0.02"]}
    texel = {"A": 0.03, "B": 0.02}
    failures = []

    def cmd(which):
        return [args.binary, "run", args.input, "-o", out, "--quiet"] + params[which] + args.extra.split()

    def complete_run(which):
        t0 = time.monotonic()
        r = subprocess.run(cmd(which), stderr=subprocess.PIPE, text=True, errors="replace")
        return r.returncode, r.stderr, time.monotonic() - t0

    try:
        # Reference file lists of complete A and B runs, and the run time.
        listing = {}
        duration = 0.0
        for which in ("B", "A"):
            code, err, secs = complete_run(which)
            if code != 0:
                print(f"reference run {which} failed ({code}): {err}")
                return 1
            listing[which] = set(snapshot(out))
            duration = max(duration, secs)
        print(f"a run takes {duration:.1f} s; {args.points} kill points")
        state = "A"  # the folder now holds a complete A output
        for i in range(args.points):
            before = snapshot(out)
            other = "B" if state == "A" else "A"
            sig = signal.SIGKILL if i % 2 == 0 else signal.SIGTERM
            delay = duration * (i + 0.5) / args.points * 1.1
            p = subprocess.Popen(cmd(other), stderr=subprocess.PIPE, text=True, errors="replace")
            time.sleep(delay)
            p.send_signal(sig)
            _out, err = p.communicate()
            where = f"point {i} ({sig.name} at {delay:.2f} s, exit {p.returncode})"
            now = snapshot(out) if os.path.isdir(out) else None
            if now == before:
                seen = state
            elif now is not None and set(now) == listing[other] and texel_of(out) == texel[other]:
                seen = other  # the killed run had finished and swapped its output in
            else:
                seen = None
                failures.append(f"{where}: the folder is neither the previous nor a complete new output")
            after_kill = debris(work)
            if sig == signal.SIGTERM and after_kill:
                failures.append(f"{where}: SIGTERM left {after_kill}")
            # The next run must succeed and clean up whatever the killed one left.
            code, err, _ = complete_run(other)
            if code != 0:
                failures.append(f"{where}: the next run failed ({code}): {err.strip()}")
            left = debris(work)
            if left:
                failures.append(f"{where}: the next run left {left}")
            if set(snapshot(out)) != listing[other] or texel_of(out) != texel[other]:
                failures.append(f"{where}: the next run's output is incomplete")
            state = other
            print(f"{where}: folder was {'previous' if seen != other else 'new'} output"
                  f"{'' if seen else ' (BROKEN)'}; {len(after_kill)} leftovers after the kill, cleaned by the next run")
    finally:
        shutil.rmtree(work, ignore_errors=True)
    for f in failures:
        print("FAIL:", f)
    print("fault injection:", "ok" if not failures else f"{len(failures)} failures")
    return 0 if not failures else 1


if __name__ == "__main__":
    sys.exit(main())
