#!/usr/bin/env python3
"""Markdown summary of experiments/cross_region.sh: every number read from the files the run wrote.

    python3 experiments/cross_region_summary.py OUT BUDGET_LABEL
"""
import json
import os
import re
import sys

MIN_POINTS = 2000  # a class is scored in a unit when it has at least this many truth points
CLASSES = ("ground", "building", "tree")
SHIPPED_TRAINED_ON_DEFAULT = "montpellier fr_bat fr_centre fr_bridge stbarth"  # the 2026-12-12 checkpoint


def shipped_trained_on(out):
    """Units the scored models/default was trained on (OUT/shipped/trained_on.txt, written by the run)."""
    p = os.path.join(out, "shipped", "trained_on.txt")
    return set((open(p).read() if os.path.exists(p) else SHIPPED_TRAINED_ON_DEFAULT).split())


def read_folds(out):
    folds = []
    with open(os.path.join(out, "folds.tsv")) as f:
        for line in f:
            k, units = line.rstrip("\n").split("\t")
            folds.append((k, units.split()))
    return folds


def unit_scores(path):
    """(per-class F1 or None, weighted F1, scored points) of one eval JSON, or None when absent."""
    if not os.path.exists(path):
        return None
    d = json.load(open(path))
    f1 = {}
    for c in CLASSES:
        e = d["classes"].get(c)
        f1[c] = e["f1-score"] if e and e["# points"] >= MIN_POINTS else None
    return f1, d["weighted avg"]["f1-score"], d["points"]


def isprs_errors(eval_dir):
    """Total ground error (%) per ISPRS sample, from terraseg-eval --ground-errors text."""
    res = {}
    for name in ("samp11", "samp12"):
        for cand in (f"isprs_{name}.txt",):
            p = os.path.join(eval_dir, cand)
            if os.path.exists(p):
                rows = [l for l in open(p) if re.match(r"^\| \d", l)]
                if rows:
                    res[name] = float(rows[-1].strip().strip("|").split("|")[-1])
    return res


def passes(f1, w):
    """Issue 13's per-unit bar: building and tree F1 >= 0.85 where scored, weighted F1 >= 0.92."""
    return w >= 0.92 and all(f1[c] is None or f1[c] >= 0.85 for c in ("building", "tree"))


def fmt(v):
    return "—" if v is None else f"{v:.3f}"


def table(out, model, folds, eval_dir_of, note_of=lambda u: ""):
    lines = [f"| fold | held-out unit | scored points | ground F1 | building F1 | tree F1 | weighted F1 |",
             "|---|---|---|---|---|---|---|"]
    wf1 = []
    failing = []
    isprs = {}
    for k, units in folds:
        for u in units:
            ed = eval_dir_of(k)
            if u == "isprs":
                isprs.update(isprs_errors(ed))
                continue
            s = unit_scores(os.path.join(ed, f"{u}.json"))
            if s is None:
                lines.append(f"| {k} | {u}{note_of(u)} | missing | | | | |")
                continue
            f1, w, n = s
            lines.append(f"| {k} | {u}{note_of(u)} | {n} | " + " | ".join(fmt(f1[c]) for c in CLASSES) + f" | {w:.3f} |")
            if not note_of(u):
                wf1.append((w, u))
                if not passes(f1, w):
                    failing.append(u)
    if wf1:
        mean = sum(w for w, _ in wf1) / len(wf1)
        worst = min(wf1)
        lines.append("")
        lines.append(f"**{model}: mean weighted F1 over {len(wf1)} held-out units {mean:.3f}; worst {worst[1]} "
                     f"{worst[0]:.3f}.**")
        lines.append(f"Acceptance (issue 13): {len(wf1) - len(failing)} of {len(wf1)} units have building and tree "
                     f"F1 >= 0.85 (where scored) and weighted F1 >= 0.92"
                     + (f" (not: {', '.join(failing)})" if failing else "")
                     + f"; mean weighted F1 >= 0.94: {'yes' if mean >= 0.94 else 'no'}.")
    if isprs:
        lines.append("ISPRS total ground error (%): " + ", ".join(f"{k} {v:.2f}" for k, v in sorted(isprs.items())))
    return lines


def budget(out):
    rows = []
    p = os.path.join(out, "budget.tsv")
    if not os.path.exists(p):
        return rows
    for line in open(p).read().splitlines()[1:]:
        step, cpu, wall = line.split("\t")
        rows.append((step, float(cpu), float(wall)))
    return rows


def main():
    out, label = sys.argv[1], sys.argv[2]
    folds = read_folds(out)
    L = [f"Per-fold training budget: {label} (epochs x tiles per epoch), trained from scratch, last epoch.", ""]
    L += ["### Fold models (each scored only on the units its training never saw)", ""]
    L += table(out, "fold models", folds, lambda k: os.path.join(out, f"fold{k}", "eval"))
    if os.path.isdir(os.path.join(out, "shipped", "eval")):
        trained = shipped_trained_on(out)
        L += ["", "### Shipped models/default on the same units", "",
              f"Trained on {', '.join(sorted(trained))}: rows marked (trained on) "
              "are not held out for it and are left out of its mean.", ""]
        L += table(out, "shipped model", folds, lambda k: os.path.join(out, "shipped", "eval"),
                   lambda u: " (trained on)" if u in trained else "")
        # The fold models on exactly the units the shipped model never saw (same units, same mean).
        same = [(k, [u for u in units if u not in trained]) for k, units in folds]
        L += [""] + [l for l in table(out, "fold models on the same units", same,
                                      lambda k: os.path.join(out, f"fold{k}", "eval")) if l.startswith("**")]
    if os.path.isdir(os.path.join(out, "rf", "eval")):
        L += ["", "### Random-forest baseline (rf_peer.py) on the same folds", ""]
        L += table(out, "random forest", folds, lambda k: os.path.join(out, "rf", "eval"))
    rows = budget(out)
    if rows:
        L += ["", "### CPU budget (user + sys seconds, GNU time; wall seconds on the shared machine)", "",
              "| step group | cpu s | wall s |", "|---|---|---|"]
        groups = {}
        for step, cpu, wall in rows:
            m = re.search(r"fold(\w+)", step)
            if step.startswith("infer"):
                g = "infer (shipped)" if "models/default" in step else f"fold{m.group(1) if m else '?'} infer"
            elif step.startswith(("train", "rf")):
                g = f"{m.group(0)} {step.split(' ')[0]}" if m else step.split(" ")[0]
            else:
                g = step.split(" ")[0]
            if g.startswith("foldall"):
                g = "final model (fold all: holds out nothing; not part of the evaluation)"
            c, w = groups.get(g, (0.0, 0.0))
            groups[g] = (c + cpu, w + wall)
        for g, (c, w) in sorted(groups.items()):
            L.append(f"| {g} | {c:.0f} | {w:.0f} |")
        ev = [r for r in rows if "foldall" not in r[0]]
        L.append(f"| **whole cross-region run** (all of the above but the final model) | {sum(r[1] for r in ev):.0f} | "
                 f"{sum(r[2] for r in ev):.0f} |")
    print("\n".join(L))


if __name__ == "__main__":
    main()
