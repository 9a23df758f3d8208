#!/usr/bin/python3
"""Crash consistency of heed's outputs: kills `heed analyze`, `heed report`, `heed headpose`,
`heed track` and `heed ingest` with SIGKILL at random moments and checks that every output is then either the
previous complete result (byte-equal to a reference run) or absent, never partial; then fills
a small tmpfs (a full disk) and checks for one clear error line, exit code 4 and nothing left.

Each trial starts from one of two states, alternately: no output at all (then the outputs of
a command must appear all together or not at all) or the complete result of a previous run on
other inputs (other options, another drive, another study), so that a mix of old and new
outputs is seen: afterwards every output is the previous one, or every output is the new one. The kill
delays are spread uniformly over 0..1.1 x the command's run time (measured first, median of
3 runs); with --during-write F a share F of the trials instead kills the command while it
writes: under strace, SIGKILL injected at its k-th write/writev/pwrite64/rename/renameat/renameat2
system call, the call and k drawn uniformly among those a reference run made (`strace -c`).
Leftover hidden temporaries (.NAME.tmp-PID, files or staging folders) of killed runs are
counted (inside an output folder they are not part of the compared result), and a final
complete run checks whether it cleans them.

usage: bench/crash_consistency.py [--heed build/release/heed] [--trials 100]
                                  [--commands analyze,report,headpose,track,ingest]
                                  [--work DIR] [--no-disk-full] [--seed 1]
                                  [--images 36] [--during-write 0.0]
Exits 1 when any check fails. Needs root for the tmpfs mounts (else --no-disk-full).
"""
import argparse
import filecmp
import os
import random
import shutil
import signal
import statistics
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CROPS = os.path.join(ROOT, "..", "shared", "data", "aflw2000_dev", "crops")


def run(cmd, **kw):
    return subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def tree(path, hidden=True):
    """Relative paths of the files under `path` (a file: itself), hidden ones unless told."""
    if os.path.isfile(path):
        return {""}
    out = set()
    for d, _, files in os.walk(path):
        for f in files:
            rel = os.path.relpath(os.path.join(d, f), path)
            if hidden or not is_temp(rel):
                out.add(rel)
    return out


def files(path):
    """The files of an output: itself, or those under the folder."""
    return [path] if os.path.isfile(path) else [os.path.join(path, f) for f in tree(path)]


def is_temp(rel):
    return any(part.startswith(".") for part in rel.split(os.sep))


class Command:
    """One heed command: `argv(out)` writes the outputs `outputs` (relative to out_root);
    `prev_argv(out)` writes the same outputs from other inputs (the previous result)."""

    def __init__(self, name, argv, out_root, outputs, prev_argv):
        self.name, self.argv, self.out_root, self.outputs = name, argv, out_root, outputs
        self.prev_argv = prev_argv

    def out_paths(self):
        return [os.path.join(self.out_root, o) for o in self.outputs]


def setup(heed, work, images, recordings):
    """The inputs: a simulated study, its analysis, a few dozen face crops, detections."""
    if not os.path.isdir(CROPS):
        sys.exit(f"crash_consistency: missing {CROPS} (../shared/data, see its README)")
    study = os.path.join(work, "study")
    r = run([heed, "simulate", "-q", "--seed", "1", "--out", study])
    if r.returncode != 0:
        sys.exit("crash_consistency: heed simulate failed: " + r.stderr)
    drives = sorted(os.path.join(study, d) for d in os.listdir(study) if d.startswith("drive_"))
    sites = os.path.join(study, "sites.geojson")
    analysis_in = os.path.join(work, "analysis_in")
    analysis_prev = os.path.join(work, "analysis_prev")
    for out, extra in [(analysis_in, []), (analysis_prev, ["--fv-half-deg", "6"])]:
        r = run([heed, "analyze", "-q", *drives, "--sites", sites, "--out", out, *extra])
        if r.returncode != 0:
            sys.exit("crash_consistency: heed analyze failed: " + r.stderr)
    crops = os.path.join(work, "crops")
    os.makedirs(crops)
    for f in sorted(os.listdir(CROPS))[:images]:
        os.symlink(os.path.join(CROPS, f), os.path.join(crops, f))
    rec = os.path.join(work, "rec")
    if recordings:
        for seed, d in [("1", rec), ("2", rec + "_prev")]:
            r = run([heed, "simulate", "-q", "--seed", seed, "--format", "mcap", "--out", d])
            if r.returncode != 0:
                sys.exit("crash_consistency: heed simulate --format mcap failed: " + r.stderr)
    return drives, sites, (analysis_in, analysis_prev), crops, rec


def commands(heed, work, drives, sites, analyses, crops, rec):
    out = os.path.join(work, "out")

    def ingest(o, rec):
        return [heed, "ingest", "-q",
                *sorted(os.path.join(rec, f) for f in os.listdir(rec) if f.endswith(".mcap")),
                "--topics", os.path.join(rec, "topics.yaml"), "--out", os.path.join(o, "study")]

    return {
        "analyze": Command("analyze",
                           lambda o: [heed, "analyze", "-q", *drives, "--sites", sites,
                                      "--out", o],
                           out, ["cases.csv", "drivers.csv", "model.json", "analysis.json"],
                           lambda o: [heed, "analyze", "-q", *drives, "--sites", sites,
                                      "--fv-half-deg", "6", "--out", o]),
        "report": Command("report",
                          lambda o: [heed, "report", "-q", analyses[0], "--out",
                                     os.path.join(o, "report.html")],
                          out, ["report.html", "report_figures"],
                          lambda o: [heed, "report", "-q", analyses[1], "--out",
                                     os.path.join(o, "report.html")]),
        "headpose": Command("headpose",
                            lambda o: [heed, "headpose", "-q", crops, "--out",
                                       os.path.join(o, "head.csv"), "--fps", "30"],
                            out, ["head.csv"],
                            lambda o: [heed, "headpose", "-q", crops, "--out",
                                       os.path.join(o, "head.csv"), "--fps", "25"]),
        "track": Command("track",
                         lambda o: [heed, "track", "-q", os.path.join(drives[0], "objects.csv"),
                                    "--out", os.path.join(o, "tracks.csv")],
                         out, ["tracks.csv"],
                         lambda o: [heed, "track", "-q", os.path.join(drives[1], "objects.csv"),
                                    "--out", os.path.join(o, "tracks.csv")]),
        # 7 MCAP recordings into OUT/study/drive_X/ (staged whole, moved in one step); the
        # previous result: the 7 recordings of another study.
        "ingest": Command("ingest", lambda o: ingest(o, rec), out, ["study"],
                          lambda o: ingest(o, rec + "_prev")),
    }


def previous(cmd, work):
    """The previous result (other inputs): a folder with every output, none equal to the new."""
    prev = os.path.join(work, "prev_" + cmd.name)
    shutil.rmtree(prev, ignore_errors=True)
    os.makedirs(prev)
    r = run(cmd.prev_argv(prev))
    if r.returncode != 0:
        sys.exit(f"crash_consistency: previous run of heed {cmd.name} failed: {r.stderr}")
    return prev


def reference(cmd, work):
    """Three complete runs into a reference folder: the outputs and the median run time."""
    ref = os.path.join(work, "ref_" + cmd.name)
    times = []
    for _ in range(3):
        shutil.rmtree(ref, ignore_errors=True)
        os.makedirs(ref)
        t0 = time.monotonic()
        r = run(cmd.argv(ref))
        times.append(time.monotonic() - t0)
        if r.returncode != 0:
            sys.exit(f"crash_consistency: reference run of heed {cmd.name} failed: {r.stderr}")
    for o in cmd.outputs:
        if not os.path.exists(os.path.join(ref, o)):
            sys.exit(f"crash_consistency: heed {cmd.name} wrote no {o}")
    return ref, statistics.median(times)


def same(a, b):
    """Byte-equal files, or folders with byte-equal files."""
    if os.path.isfile(a) or os.path.isfile(b):
        return os.path.isfile(a) and os.path.isfile(b) and filecmp.cmp(a, b, shallow=False)
    ta, tb = tree(a, hidden=False), tree(b, hidden=False)
    return ta == tb and all(filecmp.cmp(os.path.join(a, f), os.path.join(b, f), shallow=False)
                            for f in ta)


def check_outputs(cmd, ref, prev, out, start_absent):
    """Problems of the outputs in `out` ([] when consistent) and the leftover temporaries.
    Consistent: every output absent or every output new (start empty); every output previous
    or every output new (start previous). An output equal to both counts as either."""
    problems = []
    new_ok, old_ok = True, not start_absent
    for o in cmd.outputs:
        p = os.path.join(out, o)
        if not os.path.exists(p):
            new_ok = False
            if start_absent:
                continue
            problems.append(f"{o}: previous result lost")
            continue
        is_new, is_old = same(p, os.path.join(ref, o)), same(p, os.path.join(prev, o))
        if not is_new and not is_old:
            problems.append(f"{o} is partial or differs from both results")
        new_ok &= is_new
        old_ok &= is_old
    if not problems:
        present = [os.path.exists(os.path.join(out, o)) for o in cmd.outputs]
        if start_absent and any(present) and not new_ok:
            have = [o for o, x in zip(cmd.outputs, present) if x]
            problems.append(f"only some outputs appeared: {', '.join(have)}")
        elif not start_absent and not new_ok and not old_ok:
            problems.append("a mix of the previous and the new outputs")
    temps = sorted(f for f in tree(out) if is_temp(f)) if os.path.isdir(out) else []
    return problems, temps


WRITE_CALLS = "write,writev,pwrite64,rename,renameat,renameat2"


def write_calls(cmd, work):
    """{syscall: calls} of the write/rename calls of a complete run (strace -c): the larger
    count of a run into an empty folder and of one replacing its result."""
    out = os.path.join(work, "strace_" + cmd.name)
    shutil.rmtree(out, ignore_errors=True)
    os.makedirs(out)
    log = os.path.join(work, "strace_" + cmd.name + ".txt")
    calls = {}
    for _ in range(2):
        r = run(["strace", "-f", "-qq", "-c", "-o", log, "-e", "trace=" + WRITE_CALLS,
                 *cmd.argv(out)])
        if r.returncode != 0:
            sys.exit(f"crash_consistency: strace of heed {cmd.name} failed: {r.stderr}")
        for line in open(log):
            f = line.split()
            if len(f) >= 5 and f[-1] in WRITE_CALLS.split(",") and f[3].isdigit():
                calls[f[-1]] = max(calls.get(f[-1], 0), int(f[3]))
    return calls


def kill_trials(cmd, ref, prev, runtime, trials, rng, during_write, calls):
    out = cmd.out_root
    survived, temps_seen, finished, watched = 0, 0, 0, 0
    failures = []
    for i in range(trials):
        start_absent = i % 2 == 0
        shutil.rmtree(out, ignore_errors=True)
        os.makedirs(out)
        if not start_absent:
            for o in cmd.outputs:
                src, dst = os.path.join(prev, o), os.path.join(out, o)
                (shutil.copytree if os.path.isdir(src) else shutil.copy2)(src, dst)
        delay = rng.uniform(0, 1.1 * runtime)
        if calls and rng.random() < during_write:  # SIGKILL at the k-th call of a write/rename
            watched += 1
            n = sum(calls.values())
            pick = rng.randrange(n)
            for name, c in sorted(calls.items()):
                if pick < c:
                    break
                pick -= c
            k = pick + 1
            delay = f"{name} #{k}"
            p = subprocess.run(["strace", "-f", "-qq", "-o", "/dev/null",
                                "-e", "trace=" + WRITE_CALLS,
                                "-e", f"inject={name}:signal=KILL:when={k}", *cmd.argv(out)],
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            if p.returncode == 0:
                finished += 1  # that thread made fewer such calls this time
        else:
            p = subprocess.Popen(cmd.argv(out), stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL)
            time.sleep(delay)
            if p.poll() is None:
                p.send_signal(signal.SIGKILL)
            else:
                finished += 1
            p.wait()
            delay = f"{delay:.3f} s"
        problems, temps = check_outputs(cmd, ref, prev, out, start_absent)
        temps_seen += 1 if temps else 0
        if problems:
            failures.append(f"trial {i} (kill at {delay}, start "
                            f"{'empty' if start_absent else 'previous'}): {'; '.join(problems)}")
        else:
            survived += 1
    # A stale temporary of a killed run: does the next complete run clean it?
    shutil.rmtree(out, ignore_errors=True)
    os.makedirs(out)
    p = subprocess.Popen(cmd.argv(out), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(runtime * 0.5)
    p.kill()
    p.wait()
    stale_before = sorted(f for f in tree(out) if is_temp(f))
    r = run(cmd.argv(out))
    stale_after = sorted(f for f in tree(out) if is_temp(f))
    problems, _ = check_outputs(cmd, ref, prev, out, True)
    if r.returncode != 0 or problems:
        failures.append(f"the run after a kill failed: {r.stderr.strip()} {problems}")
    return {"survived": survived, "trials": trials, "finished_before_kill": finished,
            "watched": watched,
            "trials_with_temps": temps_seen, "stale_before": stale_before,
            "stale_after": stale_after, "failures": failures}


def disk_full(cmd, ref, work):
    """The command writing into a tmpfs with 0, ~half or all-but-a-little of its output's size
    free: exit 4, one line on stderr, no output, no temporaries."""
    # tmpfs allocates whole 4 KiB pages: what the outputs need, in pages.
    paths = [f for o in cmd.outputs for f in files(os.path.join(ref, o))]
    pages = sum(max(1, -(-os.path.getsize(f) // 4096)) for f in paths)
    size = pages * 4096
    mnt = os.path.join(work, "full_" + cmd.name)
    os.makedirs(mnt, exist_ok=True)
    results = []
    # The filesystem: the outputs' pages plus 64 KiB; a filler file leaves `free` bytes.
    fs_bytes = size + 16 * 4096
    for label, free in [("0 bytes free", 0), ("half the output free", pages // 2 * 4096),
                        ("all but 4 KiB free", (pages - 1) * 4096)]:
        subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={fs_bytes}", "tmpfs", mnt],
                       check=True)
        try:
            out = os.path.join(mnt, "out")
            os.makedirs(out)
            st = os.statvfs(mnt)
            avail = st.f_bavail * st.f_frsize
            with open(os.path.join(mnt, "filler"), "wb") as f:
                f.write(b"\0" * max(0, avail - free))
            r = run(cmd.argv(out))
            left = sorted(tree(out))
            lines = [l for l in r.stderr.splitlines() if l.strip()]
            ok = (r.returncode == 4 and len(lines) == 1 and not left)
            if r.returncode == 0:  # it fitted after all: must be complete
                ok = all(same(os.path.join(out, o), os.path.join(ref, o)) for o in cmd.outputs)
            results.append({"case": label, "exit": r.returncode, "stderr": lines,
                            "left": left, "ok": ok})
        finally:
            subprocess.run(["umount", mnt], check=True)
    return results


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--heed", default=os.path.join(ROOT, "build", "release", "heed"))
    ap.add_argument("--trials", type=int, default=100)
    ap.add_argument("--commands", default="analyze,report,headpose,track,ingest")
    ap.add_argument("--images", type=int, default=36, help="face crops for heed headpose")
    ap.add_argument("--work", default="")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--no-disk-full", action="store_true")
    ap.add_argument("--during-write", type=float, default=0.0,
                    help="share of the trials killed the moment a temporary appears")
    a = ap.parse_args()
    rng = random.Random(a.seed)
    work = a.work or os.path.join("/tmp", f"heed_crash_{os.getpid()}")
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    heed = os.path.abspath(a.heed)
    names = a.commands.split(",")
    cmds = commands(heed, work, *setup(heed, work, a.images, "ingest" in names))
    failed = False
    print(f"{'command':<10} {'run s':>6} {'survived':>10} {'ran out':>8} {'w/ temps':>9} "
          f"{'watched':>8}  stale temp after next run")
    for name in names:
        cmd = cmds[name]
        ref, runtime = reference(cmd, work)
        prev = previous(cmd, work)
        differ = [o for o in cmd.outputs if not same(os.path.join(ref, o), os.path.join(prev, o))]
        if not differ:
            sys.exit(f"crash_consistency: heed {cmd.name}: the previous result equals the new one")
        calls = write_calls(cmd, work) if a.during_write > 0 else {}
        k = kill_trials(cmd, ref, prev, runtime, a.trials, rng, a.during_write, calls)
        stale = ("none left" if not k["stale_before"] else
                 f"{len(k['stale_before'])} -> {len(k['stale_after'])}")
        print(f"{name:<10} {runtime:6.2f} {k['survived']:>4}/{k['trials']:<5} "
              f"{k['finished_before_kill']:>8} {k['trials_with_temps']:>9} {k['watched']:>8}  "
              f"{stale}  calls {calls}; previous differs in {len(differ)}/{len(cmd.outputs)}")
        for f in k["failures"][:10]:
            print(f"    FAIL {f}")
        failed |= bool(k["failures"])
        if not a.no_disk_full:
            for d in disk_full(cmd, ref, work):
                print(f"    disk full ({d['case']}): exit {d['exit']}, "
                      f"{'ok' if d['ok'] else 'FAIL'}: {' | '.join(d['stderr'])[:200]}"
                      f"{' left: ' + ', '.join(d['left']) if d['left'] else ''}")
                failed |= not d["ok"]
    shutil.rmtree(work, ignore_errors=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
