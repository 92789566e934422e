#!/usr/bin/env python3
"""The reproduction check's fingerprint and its comparison (scripts/reproduction_check.sh).

  reproduction_check.py fingerprint RUNS_DIR OUT.json   the numbers each stage left behind
  reproduction_check.py compare HERE.json REFERENCE.json  stage by stage, equal or where not
  reproduction_check.py record HERE.json REFERENCE.json MACHINE COMMIT   make HERE the reference

A stage is its numbers exactly as the toolkit wrote them (JSON doubles): the dataset's figures
(`data stats --json`: each summed over the sequences, and a digest of all of them), every logged
loss of the evaluator's and the model's training, and every metric's mean of the evaluation. Training turns a last-bit difference into another model, so a
first stage that differs is where two machines parted; the later ones follow from it.
"""
import datetime
import hashlib
import json
import math
import sys


def losses(train_log, key):
    """Every logged loss (`key`) of a train_log.jsonl, keyed by step."""
    out = {}
    with open(train_log) as f:
        for line in f:
            entry = json.loads(line)
            if "step" in entry and key in entry:
                out[f"step {entry['step']}"] = entry[key]
    return out


def metric_means(results_json):
    """method / evaluator / metric -> mean, for every number the evaluation reports."""
    out = {}
    with open(results_json) as f:
        results = json.load(f)["results"]
    for method, groups in results.items():
        for group, metrics in groups.items():
            for metric, value in metrics.items():
                if isinstance(value, dict) and "mean" in value:
                    out[f"{method} / {group} / {metric}"] = value["mean"]
    return out


def dataset_figures(stats_json):
    """Each figure of `data stats --json` summed over the sequences, and a digest of every
    figure of every sequence (a last-bit difference anywhere changes it)."""
    with open(stats_json) as f:
        sequences = json.load(f)["sequences"]
    figures = sorted(k for k, v in sequences[0].items() if isinstance(v, (int, float)))
    out = {f"{name}, sum over {len(sequences)} sequences": math.fsum(s[name] for s in sequences)
           for name in figures}
    every_value = json.dumps([[s[name] for name in figures] for s in sequences])
    out["digest of every figure"] = hashlib.sha256(every_value.encode()).hexdigest()
    return out


STAGES = ["dataset (data stats)", "evaluator training (losses)", "model training (losses)",
          "evaluation (metric means)"]


def fingerprint(runs, out_path):
    stages = dict(zip(STAGES, [
        dataset_figures(f"{runs}/data_stats.json"),
        losses(f"{runs}/evaluator/train_log.jsonl", "loss"),
        losses(f"{runs}/model/train_log.jsonl", "total"),
        metric_means(f"{runs}/evaluation/results.json"),
    ]))
    with open(out_path, "w") as f:
        json.dump({"stages": stages}, f, indent=1, sort_keys=True)
        f.write("\n")


def relative_difference(a, b):
    if a == b:
        return 0.0
    if isinstance(a, str) or isinstance(b, str):  # a digest: equal or not
        return math.inf
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return 0.0
    scale = max(abs(a), abs(b))
    return abs(a - b) / scale if scale > 0 else abs(a - b)


def compare(here_path, reference_path):
    with open(here_path) as f:
        here = json.load(f)
    with open(reference_path) as f:
        reference = json.load(f)
    print(f"reference: {reference.get('machine', '?')}, {reference.get('date', '?')}, "
          f"commit {reference.get('commit', '?')}")
    all_equal = True
    for stage in STAGES:  # in the pipeline's order: the first that differs is where it parted
        expected = reference["stages"].get(stage, {})
        got = here["stages"].get(stage, {})
        missing = sorted(set(expected) ^ set(got))
        common = [k for k in expected if k in got]
        differing = [k for k in common if relative_difference(got[k], expected[k]) > 0]
        if not missing and not differing:
            print(f"  {stage}: identical ({len(common)} numbers)")
            continue
        all_equal = False
        line = f"  {stage}: DIFFERS, {len(differing)} of {len(common)} numbers"
        numbers = [k for k in differing if not isinstance(expected[k], str)]
        worst = max(numbers, key=lambda k: relative_difference(got[k], expected[k]), default=None)
        if worst is not None:
            line += (f"; largest relative difference {relative_difference(got[worst], expected[worst]):.3g}"
                     f" at {worst} ({got[worst]!r} here, {expected[worst]!r} there)")
        line += "".join(f"; {k} differs" for k in differing if isinstance(expected[k], str))
        if missing:
            line += f"; {len(missing)} keys on one side only, e.g. {missing[0]}"
        print(line)
    print("reproduced bit for bit" if all_equal else "not reproduced bit for bit")


def record(here_path, reference_path, machine, commit):
    with open(here_path) as f:
        stages = json.load(f)["stages"]
    with open(reference_path, "w") as f:
        json.dump({"machine": machine, "date": datetime.date.today().isoformat(), "commit": commit,
                   "stages": stages}, f, indent=1, sort_keys=True)
        f.write("\n")


def main(argv):
    if len(argv) == 4 and argv[1] == "fingerprint":
        fingerprint(argv[2], argv[3])
    elif len(argv) == 4 and argv[1] == "compare":
        compare(argv[2], argv[3])
    elif len(argv) == 6 and argv[1] == "record":
        record(*argv[2:])
    else:
        sys.exit(__doc__)


if __name__ == "__main__":
    main(sys.argv)
