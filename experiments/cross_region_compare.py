#!/usr/bin/env python3
"""Side by side: the held-out units' weighted F1 of several cross-region runs (recipes, inference
variants, seeds), each an OUT folder of experiments/cross_region.sh with scored folds.

    python3 experiments/cross_region_compare.py NAME=OUT [NAME=OUT ...]

Prints one markdown table: a row per held-out unit, a column per run, then the mean, the worst unit,
how many units pass issue 13's per-unit bar, how many units each run scores above / below the
first run (by more than 0.005), and the ISPRS total ground errors of fold 1's model.
A run whose folds are not all scored shows "—" for the missing units; its mean is then over the
units it has and says so."""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from cross_region_summary import isprs_errors, passes, read_folds, unit_scores  # noqa: E402


def scores(out):
    """unit -> (per-class F1, weighted F1) of every scored held-out unit of one run."""
    res = {}
    folds = read_folds(out) if os.path.exists(os.path.join(out, "folds.tsv")) else default_folds(out)
    for k, units in folds:
        for u in units:
            s = unit_scores(os.path.join(out, f"fold{k}", "eval", f"{u}.json"))
            if s:
                res[u] = (s[0], s[1])
    return res


def default_folds(out):
    """The folds of a run that has no folds.tsv yet (its summary step did not run): every
    fold<k>/eval folder's units (isprs_*.json: ground errors, in the ISPRS row)."""
    folds = []
    for k in ("1", "2", "3", "4"):
        d = os.path.join(out, f"fold{k}", "eval")
        if os.path.isdir(d):
            folds.append((k, sorted(f[:-5] for f in os.listdir(d) if f.endswith(".json") and not f.startswith("isprs_"))))
    return folds


def main(args):
    runs = [a.split("=", 1) for a in args]
    got = {name: scores(out) for name, out in runs}
    names = [n for n, _ in runs]
    units = []
    for n in names:
        units += [u for u in got[n] if u not in units]
    print("| held-out unit | " + " | ".join(names) + " |")
    print("|---|" + "---|" * len(names))
    for u in units:
        print(f"| {u} | " + " | ".join(f"{got[n][u][1]:.3f}" if u in got[n] else "—" for n in names) + " |")

    def cells(f):
        return " | ".join(f(n) for n in names)

    def mean(n):
        w = [s[1] for s in got[n].values()]
        part = "" if len(w) == len(units) else f" ({len(w)} of {len(units)} units)"
        return f"**{sum(w) / len(w):.3f}**{part}" if w else "—"

    def worst(n):
        return " ".join(f"{u} {s[1]:.3f}" for u, s in [min(got[n].items(), key=lambda e: e[1][1])]) if got[n] else "—"

    first = names[0]

    def wins(n):
        common = [u for u in got[n] if u in got[first]]
        up = sum(got[n][u][1] > got[first][u][1] + 0.005 for u in common)
        down = sum(got[n][u][1] < got[first][u][1] - 0.005 for u in common)
        return "—" if n == first else f"{up} / {down}"

    def isprs(n):
        e = isprs_errors(os.path.join(dict(runs)[n], "fold1", "eval"))
        return " / ".join(f"{e[s]:.2f}" if s in e else "-" for s in ("samp11", "samp12"))

    print(f"| **mean** | {cells(mean)} |")
    print(f"| worst | {cells(worst)} |")
    print(f"| units passing the per-unit bar | {cells(lambda n: str(sum(passes(*s) for s in got[n].values())))} |")
    print(f"| units above / below {first} (> 0.005) | {cells(wins)} |")
    print(f"| ISPRS samp11 / samp12 total error % | {cells(isprs)} |")


if __name__ == "__main__":
    if len(sys.argv) < 2 or any("=" not in a for a in sys.argv[1:]):
        sys.exit("usage: cross_region_compare.py NAME=OUT [NAME=OUT ...]")
    main(sys.argv[1:])
