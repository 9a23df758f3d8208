"""heed from Python (issue #21): drives as pandas DataFrames, studies analysed into the cases
table `heed analyze` writes, the paper's cascade fitted and applied, and `heed fleet` on Dask.

    import heed
    d = heed.open_drive("study/drive_A")                  # .head, .objects, .ego DataFrames
    a = heed.analyze(["study/drive_A", "study/drive_B"], sites="study/sites.geojson")
    a.cases                                               # the rows and columns of cases.csv
    model = heed.fit_cascade(a.cases); heed.apply_cascade(model, a.cases)

Errors are heed.Error with heed's one-line message (and the exit code `heed` would give in
`.code`). Needs Debian's /usr/bin/python3 (the module is built for it) and python3-pandas.
"""
import io as _io
import json as _json

import _heed

Error = _heed.Error
__version__ = _heed.__version__
StudyInputs = _heed.StudyInputs
Part = _heed.Part


def _pd():
    import pandas
    return pandas


def _study(inputs, topics=None, sites=None):
    return _heed.StudyInputs(topics=str(topics or ""), sites=str(sites or ""),
                             inputs=[str(p) for p in inputs])


class Drive:
    """One drive read whole: head, objects, ego as DataFrames, meta as a dict."""

    def __init__(self, tables):
        pd = _pd()
        self.meta = tables["meta"]
        self.head = pd.DataFrame(tables["head"])
        self.objects = pd.DataFrame(tables["objects"])
        self.ego = pd.DataFrame(tables["ego"])
        self.warnings = list(tables.get("warnings", []))

    @property
    def name(self):
        return self.meta["drive"]

    def __repr__(self):
        return (f"heed.Drive({self.name!r}: {len(self.head)} head, {len(self.objects)} objects, "
                f"{len(self.ego)} ego rows)")


def open_drive(path, topics=None, roles="all"):
    """A drive folder, or a recording with its topic map, as DataFrames. roles="named": only
    the roles the topic map names (as `heed ingest`; a bag with odometry alone, say)."""
    path = str(path)
    return Drive(_heed.open_drive(path, _study([path], topics), roles))


def _options(method="paper", seed=0, **more):
    o = {"method": method, "seed": int(seed)}
    o.update(more)
    return o


class Analysis:
    """A study analysed: cases / drivers DataFrames (the columns of cases.csv / drivers.csv),
    the model (dict of model.json), every file `heed analyze` writes (`files`, name -> bytes)."""

    def __init__(self, files, warnings, fitted):
        pd = _pd()
        self.files = dict(files)
        self.warnings = list(warnings)
        self.fitted = fitted
        self.cases = pd.read_csv(_io.BytesIO(self.files["cases.csv"]), keep_default_na=False,
                                 na_values=[""])
        self.drivers = pd.read_csv(_io.BytesIO(self.files["drivers.csv"]))
        self.model = _json.loads(self.files["model.json"])

    def __repr__(self):
        return f"heed.Analysis({len(self.cases)} cases, model {'fitted' if self.fitted else 'applied'})"


def analyze_input(path, study, **options):
    """One input -> a Part (its cases and metrics); what a fleet task computes."""
    return _heed.analyze_input(str(path), study, _options(**options))


def classify(parts, study, inputs, model=None, **options):
    """Parts in input order -> Analysis (the cascade fitted once on all cases, or `model`)."""
    opts = _options(**options)
    s = _heed.classify(list(parts), study, opts, str(model or ""))
    return Analysis(s.files([str(p) for p in inputs], study, str(model or "")), s.warnings,
                    s.fitted)


def analyze(inputs, topics=None, sites=None, method="paper", model=None, seed=0, **options):
    """Like `heed analyze INPUTS... [--topics] [--sites] [--method] [--model] [--seed]`, in
    memory: returns an Analysis (nothing is written)."""
    inputs = [str(p) for p in ([inputs] if isinstance(inputs, (str, bytes)) else inputs)]
    study = _study(inputs, topics, sites)
    parts = [analyze_input(p, study, method=method, seed=seed, **options) for p in inputs]
    return classify(parts, study, inputs, model=model, method=method, seed=seed, **options)


_FEATURES = ["n_vehicle", "n_pedestrian", "fv_vehicle", "pv_vehicle", "fv_pedestrian",
             "pv_pedestrian", "vehicle_share", "head_coverage"]


def _feature_columns(cases):
    import numpy as np
    missing = [c for c in _FEATURES if c not in cases]
    if missing:
        raise Error(f"features: no column {missing[0]!r} (the columns of cases.csv)")
    return {c: np.asarray(cases[c], dtype=float) for c in _FEATURES}


def fit_cascade(cases, seed=0):
    """The paper's cascade (docs/method.md M8) fitted on a cases table (a DataFrame with cases.csv's
    feature columns); returns the model as model.json's dict."""
    return _json.loads(_heed.fit_cascade(_feature_columns(cases), _options(seed=seed)))


def apply_cascade(model, cases):
    """Labels a cases table with a model (model.json's dict or text, or its path): a DataFrame
    of eligible, s_vehicle, s_pedestrian, scenario, attention, one row per case."""
    import os
    if isinstance(model, dict):
        text = _json.dumps(model)
    elif isinstance(model, str) and not model.lstrip().startswith("{") and os.path.exists(model):
        with open(model) as f:
            text = f.read()
    else:
        text = str(model)
    cols = _heed.apply_cascade(text, _feature_columns(cases))
    return _pd().DataFrame(cols, index=getattr(cases, "index", None))
