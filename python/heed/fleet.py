"""`heed fleet` (issue #21): a study of many recordings mapped over a Dask cluster.

    heed fleet run MANIFEST --out DIR [--scheduler tcp://HOST:PORT | --workers N] [--topics F]
                   [--sites F] [--method paper|heed] [--model F] [--seed N] [-q]
    heed fleet worker tcp://HOST:PORT [--nthreads K] [dask-worker options...]

Each recording of MANIFEST is one Dask task (recording -> drive -> per-case features, in the
worker's process through the module); the client keeps each result under DIR/parts/ (keyed by
the recording's identity, heed's build and the options), fits the cascade once on all cases (or
applies --model) and writes DIR/cases.csv, drivers.csv, model.json, analysis.json, fleet.json
all or nothing, as `heed analyze` writes its folder. A rerun on the same DIR reuses every part
whose key still matches. Exit status: 0, 2 bad input, 3 cannot fit, 4 I/O, 7 partial (some
recordings failed: listed in fleet.json, the files hold the others).
"""
import argparse
import csv
import hashlib
import io
import json
import logging
import os
import sys
import time

EXIT_OK = 0
EXIT_BAD_INPUT = 2
EXIT_IO = 4
EXIT_PARTIAL = 7

COLUMNS = ("recording", "topics", "sites", "vehicle", "date")
# Everything a fleet run writes into DIR (a previous run's files are replaced as one folder).
FLEET_FILES = {"cases.csv", "drivers.csv", "model.json", "analysis.json", "fleet.json",
               "cases_evidence.csv", "objects_attention.csv", "detections.csv", "parts"}
PART_FORMAT = 1


class FleetError(Exception):
    def __init__(self, message, code=EXIT_BAD_INPUT):
        super().__init__(message)
        self.code = code


def _say(quiet, msg):
    if not quiet:
        print(f"heed fleet: {msg}", file=sys.stderr, flush=True)


# ---------------------------------------------------------------------------------------------
# The manifest

class Row:
    def __init__(self, line, recording, path, topics, sites, vehicle, date):
        self.line = line            # line of the manifest (1 = header)
        self.recording = recording  # as written in the manifest
        self.path = path            # resolved against the manifest's folder
        self.topics = topics        # resolved, "" for none
        self.sites = sites
        self.vehicle = vehicle
        self.date = date
        self.drive = None
        self.key = None


def read_manifest(manifest, topics_flag="", sites_flag=""):
    """MANIFEST's rows: `recording` (required), optional topics, sites, vehicle, date; paths
    relative to the manifest's folder; an empty topics / sites cell takes the flag's value."""
    try:
        with open(manifest, newline="", encoding="utf-8") as f:
            text = f.read()
    except OSError as e:
        raise FleetError(f"{manifest}: cannot read the manifest ({e.strerror})", EXIT_IO)
    except UnicodeDecodeError:
        raise FleetError(f"{manifest}: not a UTF-8 CSV file")
    base = os.path.dirname(os.path.abspath(manifest))
    reader = csv.reader(io.StringIO(text))
    try:
        header = next(reader)
    except StopIteration:
        raise FleetError(f"{manifest}: empty manifest (a CSV with a 'recording' column)")
    except csv.Error as e:
        raise FleetError(f"{manifest}:1: {e}")
    header = [h.strip() for h in header]
    for h in header:
        if h not in COLUMNS:
            raise FleetError(f"{manifest}:1: unknown column '{h}' (columns: {', '.join(COLUMNS)})")
    if len(set(header)) != len(header):
        raise FleetError(f"{manifest}:1: a column is named twice")
    if "recording" not in header:
        raise FleetError(f"{manifest}:1: no 'recording' column")

    def resolve(p):
        return p if os.path.isabs(p) else os.path.normpath(os.path.join(base, p))

    rows = []
    try:
        for cells in reader:
            line = reader.line_num
            if not cells or all(not c.strip() for c in cells):
                continue
            if len(cells) != len(header):
                raise FleetError(f"{manifest}:{line}: {len(cells)} fields, the header has "
                                 f"{len(header)}")
            v = {h: c.strip() for h, c in zip(header, cells)}
            if not v["recording"]:
                raise FleetError(f"{manifest}:{line}: empty 'recording'")
            topics = resolve(v["topics"]) if v.get("topics") else topics_flag
            sites = resolve(v["sites"]) if v.get("sites") else sites_flag
            rows.append(Row(line, v["recording"], resolve(v["recording"]), topics or "",
                            sites or "", v.get("vehicle", ""), v.get("date", "")))
    except csv.Error as e:
        raise FleetError(f"{manifest}:{reader.line_num}: {e}")
    if not rows:
        raise FleetError(f"{manifest}: no recording listed")
    return rows


# ---------------------------------------------------------------------------------------------
# Identity of a part: the recording's files, heed's build, the options, the topic map and sites

def _file_identity(path):
    st = os.stat(path)
    return [st.st_size, st.st_mtime_ns]


def recording_identity(path):
    """The recording's absolute path and (size, mtime) of each of its files (a folder: every
    file under it; a recording file: it and its STEM.yaml drive keys beside it)."""
    real = os.path.realpath(path)
    files = []
    if os.path.isdir(real):
        for root, dirs, names in os.walk(real):
            dirs.sort()
            for n in sorted(names):
                p = os.path.join(root, n)
                files.append([os.path.relpath(p, real)] + _file_identity(p))
    elif os.path.exists(real):
        files.append([os.path.basename(real)] + _file_identity(real))
        stem = os.path.splitext(real)[0] + ".yaml"
        if os.path.exists(stem):
            files.append([os.path.basename(stem)] + _file_identity(stem))
    return {"path": real, "files": files}


def _content_sha(path, cache={}):
    if not path:
        return ""
    ident = (os.path.realpath(path), *_file_identity(path))
    if ident not in cache:
        h = hashlib.sha256()
        with open(path, "rb") as f:
            for chunk in iter(lambda: f.read(1 << 20), b""):
                h.update(chunk)
        cache[ident] = h.hexdigest()
    return cache[ident]


def build_identity():
    """heed's version and a hash of the module that computes the parts."""
    import _heed
    h = hashlib.sha256()
    with open(_heed.__file__, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return {"version": _heed.__version__, "module": h.hexdigest()}


def part_key(row, build, analysis_options):
    ident = {"format": PART_FORMAT, "heed": build, "options": analysis_options,
             "recording": recording_identity(row.path),
             "topics": _content_sha(row.topics), "sites": _content_sha(row.sites)}
    return hashlib.sha256(json.dumps(ident, sort_keys=True).encode()).hexdigest()


# ---------------------------------------------------------------------------------------------
# The task (runs on a worker)

_STUDIES = {}


def _study_inputs(topics, sites, path):
    import _heed
    key = (topics, sites, _content_sha(topics) if topics else "", _content_sha(sites) if sites else "")
    s = _STUDIES.get(key)
    if s is None:
        s = _heed.StudyInputs(topics=topics, sites=sites, inputs=[path])
        if len(_STUDIES) > 16:
            _STUDIES.clear()
        _STUDIES[key] = s
    return s


def _peak_rss_mib():
    import resource
    return round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, 1)


def analyze_task(path, topics, sites, options):
    """One recording -> its part (bytes) and where / how long it ran."""
    import _heed
    t0 = time.monotonic()
    worker = ""
    try:
        from distributed import get_worker
        worker = get_worker().address
    except Exception:  # not on a Dask worker (tests call it directly)
        pass
    study = _study_inputs(topics, sites, path)
    part = _heed.analyze_input(path, study, options)
    return {"part": part.to_bytes(), "worker": worker, "seconds": time.monotonic() - t0,
            "pid": os.getpid()}


# ---------------------------------------------------------------------------------------------
# The run

def _write_atomic(path, data):
    tmp = f"{os.path.dirname(path)}/.{os.path.basename(path)}.tmp-{os.getpid()}"
    # No fsync: a part cut short by a crash fails its hash and is recomputed, never used.
    with open(tmp, "wb") as f:
        f.write(data)
    os.replace(tmp, path)


def _cases_with_columns(cases_csv, rows_per_case):
    """cases.csv with recording, vehicle, date appended to each case's row."""
    lines = cases_csv.decode().split("\n")
    out = io.StringIO()
    w = csv.writer(out, lineterminator="")
    out.write(lines[0] + ",recording,vehicle,date\n")
    body = [l for l in lines[1:] if l]
    if len(body) != len(rows_per_case):
        raise FleetError(f"internal: {len(body)} case rows for {len(rows_per_case)} cases", 1)
    for line, row in zip(body, rows_per_case):
        out.write(line + ",")
        w.writerow([row.recording, row.vehicle, row.date])
        out.write("\n")
    return out.getvalue().encode()


def _check_sites_per_file(ok_rows, parts_by_row, studies):
    """Per-row sites files: each file's sites checked against the cases of its own rows (what
    `heed analyze --sites` checks for one study)."""
    warnings = []
    by_file = {}
    for r in ok_rows:
        by_file.setdefault(r.sites, []).append(r)
    for sites, rows in by_file.items():
        if not sites:
            continue
        used = set()
        for r in rows:
            used.update(parts_by_row[r.line].case_sites)
        if not used:
            raise FleetError(f"{sites}: no site matches any case (no ego.csv position of any lap "
                             f"lies inside a site polygon; check the map frame)")
        for name in studies[(rows[0].topics, sites)].site_names:
            if name not in used:
                warnings.append(f"{sites}: site '{name}' matches no case")
    return warnings


def run(args):
    import _heed
    quiet = args.quiet
    t_start = time.monotonic()
    rows = read_manifest(args.manifest, args.topics or "", args.sites or "")
    options = {"method": args.method, "seed": args.seed}
    analysis_options = {"method": args.method}  # what a part depends on (the seed, the model
    #                                             only classify)
    out_dir = args.out
    if os.path.exists(out_dir) and not os.path.isdir(out_dir):
        raise FleetError(f"{out_dir}: --out is not a folder")
    if args.model and not os.path.isfile(args.model):
        raise FleetError(f"{args.model}: no such model file")

    # The study inputs of each (topics, sites) pair, read once on the client (drive names, and
    # the checks the workers would otherwise each fail on).
    studies = {}
    for r in rows:
        k = (r.topics, r.sites)
        if k not in studies:
            try:
                studies[k] = _heed.StudyInputs(
                    topics=r.topics, sites=r.sites,
                    inputs=[x.path for x in rows if (x.topics, x.sites) == k])
            except _heed.Error as e:
                raise FleetError(str(e), e.code)

    # Drive names, unique across the manifest (before anything runs).
    failed = {}  # row line -> message
    names = {}
    for r in rows:
        if not os.path.exists(r.path):
            failed[r.line] = f"{r.path}: no such drive folder or recording"
            continue
        try:
            r.drive = _heed.drive_name(r.path, studies[(r.topics, r.sites)])
        except _heed.Error as e:
            failed[r.line] = str(e)
            continue
        if r.drive in names:
            other = names[r.drive]
            raise FleetError(
                f"{args.manifest}: recordings '{other.recording}' (line {other.line}) and "
                f"'{r.recording}' (line {r.line}) have the same drive name '{r.drive}' (drive "
                f"names must be unique in a fleet: set 'drive' in drive.yaml or the recording's "
                f"STEM.yaml)")
        names[r.drive] = r

    build = build_identity()
    parts_dir = os.path.join(out_dir, "parts")

    def write_part(name, data):  # DIR/parts/ made at the first part (nothing for a failed start)
        try:
            os.makedirs(parts_dir, exist_ok=True)
            _write_atomic(os.path.join(parts_dir, name), data)
        except OSError as e:
            raise FleetError(f"{os.path.join(parts_dir, name)}: cannot write ({e.strerror})",
                             EXIT_IO)

    # Parts already there (a previous run, killed or not) are reused.
    info = {}   # line -> dict for fleet.json
    parts = {}  # line -> _heed.Part
    todo = []
    for r in rows:
        if r.line in failed:
            continue
        r.key = part_key(r, build, analysis_options)
        pfile = os.path.join(parts_dir, r.key + ".part")
        if os.path.exists(pfile):
            try:
                with open(pfile, "rb") as f:
                    p = _heed.Part.from_bytes(f.read(), pfile)
                meta = {}
                mfile = os.path.join(parts_dir, r.key + ".json")
                if os.path.exists(mfile):
                    with open(mfile) as f:
                        meta = json.load(f)
                parts[r.line] = p
                info[r.line] = {"status": "reused", "worker": meta.get("worker", ""),
                                "seconds": meta.get("seconds")}
                continue
            except (_heed.Error, OSError, ValueError) as e:
                _say(quiet, f"{pfile}: recomputed ({e})")
        todo.append(r)
    n_reused = len(parts)
    if n_reused:
        _say(quiet, f"{n_reused} of {len(rows)} recording(s) reused from {parts_dir}")

    scheduler = "none"
    n_workers = 0
    peak_rss = {}
    tasks_seconds = 0.0
    cluster_seconds = 0.0
    if todo:
        try:
            import distributed
        except ImportError as e:
            raise FleetError(f"heed fleet needs Dask distributed (Debian package "
                             f"python3-distributed): {e}", EXIT_IO)
        if not os.environ.get("HEED_FLEET_DEBUG"):
            for name in ("distributed", "tornado", "asyncio"):
                logging.getLogger(name).setLevel(logging.CRITICAL)
        cluster = None
        try:
            if args.scheduler:
                client = distributed.Client(args.scheduler, timeout=args.connect_timeout_s)
                scheduler = args.scheduler
            else:
                n = args.workers or os.cpu_count() or 1
                cluster = distributed.LocalCluster(
                    n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                    dashboard_address=None, silence_logs=logging.CRITICAL)
                client = distributed.Client(cluster)
                scheduler = "local"
        except (OSError, TimeoutError) as e:
            raise FleetError(f"cannot reach the Dask scheduler {args.scheduler or '(local)'}: {e}",
                             EXIT_IO)
        cluster_seconds = time.monotonic() - t_start
        try:
            n_workers = len(client.scheduler_info().get("workers", {}))
            _say(quiet, f"{len(todo)} recording(s) on {scheduler} "
                        f"({n_workers} worker(s) now)")
            t_tasks = time.monotonic()
            futures = {}
            for r in todo:
                f = client.submit(analyze_task, r.path, r.topics, r.sites, options,
                                  key=f"heed-{r.drive}-{r.key[:16]}", pure=False)
                futures[f] = r
            done = 0
            for f in distributed.as_completed(list(futures)):
                r = futures[f]
                done += 1
                try:
                    res = f.result()
                except Exception as e:  # the recording's own failure (heed.Error) or the task's
                    msg = str(e) if isinstance(e, _heed.Error) else f"{type(e).__name__}: {e}"
                    failed[r.line] = msg
                    _say(quiet, f"[{done}/{len(todo)}] {r.recording}: failed: {msg}")
                    continue
                pbytes = res["part"]
                try:
                    parts[r.line] = _heed.Part.from_bytes(pbytes, r.recording)
                except _heed.Error as e:
                    failed[r.line] = str(e)
                    continue
                meta = {"recording": r.path, "drive": r.drive, "worker": res["worker"],
                        "seconds": res["seconds"], "heed": build["version"]}
                write_part(r.key + ".part", pbytes)
                write_part(r.key + ".json", (json.dumps(meta, indent=1) + "\n").encode())
                info[r.line] = {"status": "done", "worker": res["worker"],
                                "seconds": round(res["seconds"], 4)}
                _say(quiet, f"[{done}/{len(todo)}] {r.recording}: {parts[r.line].n_cases} "
                            f"case(s) on {res['worker']} in {res['seconds']:.2f} s")
            tasks_seconds = time.monotonic() - t_tasks
            n_workers = max(n_workers, len(client.scheduler_info().get("workers", {})))
            try:
                peak_rss = client.run(_peak_rss_mib)
            except Exception:  # a worker gone meanwhile: no figure rather than no result
                peak_rss = {}
        finally:
            client.close()
            if cluster is not None:
                cluster.close()

    # The study: every recording that finished, in manifest order, classified once.
    ok_rows = [r for r in rows if r.line in parts]
    if not ok_rows:
        for r in rows:
            print(f"heed: error: {failed.get(r.line, '')}", file=sys.stderr)
        raise FleetError("fleet: no recording could be analysed", EXIT_BAD_INPUT)
    t_fit = time.monotonic()
    one_sites = len({r.sites for r in ok_rows}) == 1
    first = ok_rows[0]
    if one_sites:
        study = studies[(first.topics, first.sites)]
        extra_warnings = []
    else:
        study = _heed.StudyInputs(topics="", sites="", inputs=[])
        extra_warnings = _check_sites_per_file(ok_rows, parts, studies)
    try:
        s = _heed.classify([parts[r.line] for r in ok_rows], study, options, args.model or "")
    except _heed.Error as e:
        raise FleetError(str(e), e.code)
    files = dict(s.files([r.path for r in ok_rows], study, args.model or ""))
    fit_seconds = time.monotonic() - t_fit
    rows_per_case = []
    for r in ok_rows:
        rows_per_case += [r] * parts[r.line].n_cases
    files["cases.csv"] = _cases_with_columns(files["cases.csv"], rows_per_case)

    n_failed = len(failed)
    fleet = {
        "format": "heed-fleet", "version": 1, "heed": build["version"],
        "manifest": os.path.abspath(args.manifest), "scheduler": scheduler,
        "workers": n_workers, "method": args.method, "seed": args.seed,
        "model": args.model or "", "topics": os.path.abspath(args.topics) if args.topics else "",
        "sites": os.path.abspath(args.sites) if args.sites else "",
        "summary": {"recordings": len(rows), "done": len(parts) - n_reused, "reused": n_reused,
                    "failed": n_failed, "cases": s.n_cases},
        "seconds": round(time.monotonic() - t_start, 3),
        "cluster_seconds": round(cluster_seconds, 3), "tasks_seconds": round(tasks_seconds, 3),
        "classify_seconds": round(fit_seconds, 4),
        "worker_peak_rss_mib": peak_rss,
        "warnings": list(s.warnings) + extra_warnings,
        "recordings": []}
    for r in rows:
        e = {"recording": r.recording, "path": r.path, "drive": r.drive, "vehicle": r.vehicle,
             "date": r.date, "line": r.line}
        if r.line in parts:
            e.update(info[r.line])
            e["cases"] = parts[r.line].n_cases
            e["part"] = f"parts/{r.key}.part"
            e["error"] = None
        else:
            e.update({"status": "failed", "worker": "", "seconds": None, "cases": 0,
                      "part": None, "error": failed[r.line]})
        fleet["recordings"].append(e)
    files["fleet.json"] = (json.dumps(fleet, indent=2) + "\n").encode()
    # The parts of this run go into the new folder too (a part of another key is dropped).
    for r in ok_rows:
        for ext in (".part", ".json"):
            p = os.path.join(parts_dir, r.key + ext)
            if os.path.exists(p):
                with open(p, "rb") as f:
                    files[f"parts/{r.key}{ext}"] = f.read()
    protect = [r.path for r in rows] + [x for x in (args.topics, args.sites, args.model,
                                                     args.manifest) if x]
    protect += sorted({r.topics for r in rows if r.topics} | {r.sites for r in rows if r.sites})
    try:
        target = _heed.write_folder(out_dir, sorted(files.items()), FLEET_FILES, protect)
    except _heed.Error as e:
        raise FleetError(str(e), e.code)
    for w in fleet["warnings"]:
        _say(quiet, f"warning: {w}")
    _say(quiet, f"{len(ok_rows)} recording(s) ({len(parts) - n_reused} run, {n_reused} reused), "
                f"{n_failed} failed, {s.n_cases} case(s), model "
                f"{'fitted' if s.fitted else 'applied'} in {fit_seconds:.2f} s; wrote "
                f"{target or out_dir}/cases.csv, drivers.csv, model.json, fleet.json")
    if n_failed:
        for r in rows:
            if r.line in failed:
                print(f"heed: error: {r.recording}: {failed[r.line]}", file=sys.stderr)
        return EXIT_PARTIAL
    return EXIT_OK


def worker(args, extra):
    """A Dask worker that runs heed's tasks (dask-worker with heed's package on its path)."""
    try:
        import distributed  # noqa: F401
        import distributed.cli.dask_worker as dw
    except ImportError as e:
        raise FleetError(f"heed fleet worker needs Dask distributed (Debian package "
                         f"python3-distributed): {e}", EXIT_IO)
    import _heed  # noqa: F401  (fails here, not in the first task, when the module is missing)
    argv = [args.scheduler, "--nthreads", str(args.nthreads), "--no-dashboard",
            "--preload", "heed.fleet"] + extra
    sys.argv = ["heed fleet worker"] + argv
    return dw.main()


def _module_missing(e):
    return FleetError(f"cannot import heed's module _heed ({e}): build the _heed target "
                      f"(pybind11-dev, python3-dev) and run with Debian's /usr/bin/python3", EXIT_IO)


class _Parser(argparse.ArgumentParser):
    """Command-line mistakes as heed gives them: one line, exit 2."""

    def error(self, message):
        line = " ".join(message.split())
        print(f"heed: error: {self.prog}: {line} (see heed fleet --help)", file=sys.stderr)
        sys.exit(EXIT_BAD_INPUT)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    p = _Parser(
        prog="heed fleet",
        description="Many recordings on a Dask cluster: `run` maps a manifest's recordings over "
                    "workers (one task each), fits once and writes DIR/cases.csv, drivers.csv, "
                    "model.json, fleet.json (docs/format.md); `worker` starts a Dask worker "
                    "that runs heed's tasks.")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="Analyse a manifest of recordings on a Dask cluster")
    r.add_argument("manifest", help="CSV: recording[,topics,sites,vehicle,date]")
    r.add_argument("--out", required=True, help="Output folder (DIR/parts/ keeps the parts)")
    g = r.add_mutually_exclusive_group()
    g.add_argument("--scheduler", help="tcp://HOST:PORT of a running Dask scheduler")
    g.add_argument("--workers", type=int, help="Local cluster of N worker processes (default: "
                                               "the cores)")
    r.add_argument("--topics", help="Topic map for the recordings (a row's 'topics' overrides)")
    r.add_argument("--sites", help="Sites GeoJSON (a row's 'sites' overrides)")
    r.add_argument("--method", choices=["paper", "heed"], default="paper")
    r.add_argument("--model", help="Classify with a saved model.json instead of fitting")
    r.add_argument("--seed", type=int, default=0, help="K-Means seed")
    r.add_argument("--connect-timeout-s", type=float, default=30.0)
    r.add_argument("-q", "--quiet", action="store_true")
    w = sub.add_parser("worker", help="Start a Dask worker that runs heed's tasks")
    w.add_argument("scheduler", help="tcp://HOST:PORT")
    w.add_argument("--nthreads", type=int, default=1)
    try:
        args, extra = p.parse_known_args(argv)
        if args.command == "run":
            if extra:
                p.error(f"unrecognized arguments: {' '.join(extra)}")
            if args.workers is not None and args.workers < 1:
                raise FleetError("--workers: must be at least 1")
            return run(args)
        return worker(args, extra)
    except FleetError as e:
        print(f"heed: error: {e}", file=sys.stderr)
        return e.code
    except ImportError as e:
        if getattr(e, "name", "") != "_heed":
            raise
        print(f"heed: error: {_module_missing(e)}", file=sys.stderr)
        return EXIT_IO
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
