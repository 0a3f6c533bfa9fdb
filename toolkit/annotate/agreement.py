"""Inter-annotator agreement over the doubly annotated examples (``annotate/double/ID/USER.json``).

Per layer: **exact match**, the share of examples whose two versions ground every phrase of that layer
identically (trees must be equal too); and **Cohen's kappa** over grounding symbols: for each example,
each phrase path both versions have and each symbol either annotator used anywhere in that layer of
that example, both annotators make a yes/no decision; kappa = (p_o - p_e) / (1 - p_e) over all those
decisions, p_e from each annotator's own yes-rate.
"""

from __future__ import annotations

import json
from pathlib import Path

from .store import Workspace

LAYERS = ("perception", "annotation", "behavior")


def _pairs(ws: Workspace) -> list[tuple[str, dict, dict]]:
    out = []
    if not ws.double.is_dir():
        return out
    for d in sorted(p for p in ws.double.iterdir() if p.is_dir()):
        files = sorted(d.glob("*.json"))
        if len(files) >= 2:
            a, b = (json.loads(Path(f).read_text(encoding="utf-8")) for f in files[:2])
            out.append((d.name, a, b))
    return out


def kappa(decisions: list[tuple[bool, bool]]) -> float | None:
    n = len(decisions)
    if n == 0:
        return None
    po = sum(a == b for a, b in decisions) / n
    pa = sum(a for a, _b in decisions) / n
    pb = sum(b for _a, b in decisions) / n
    pe = pa * pb + (1 - pa) * (1 - pb)
    if pe >= 1.0:
        return 1.0 if po == 1.0 else 0.0
    return (po - pe) / (1 - pe)


def agreement(ws: Workspace) -> dict:
    pairs = _pairs(ws)
    layers = {}
    for layer in LAYERS:
        exact = 0
        decisions: list[tuple[bool, bool]] = []
        n = 0
        for _eid, a, b in pairs:
            ga, gb = a.get("groundings", {}), b.get("groundings", {})
            if not any(layer in g for g in ga.values()):
                continue
            n += 1
            same_tree = a.get("tree") == b.get("tree")
            paths = sorted(set(ga) & set(gb))
            la = {p: set(ga[p].get(layer, ())) for p in paths}
            lb = {p: set(gb[p].get(layer, ())) for p in paths}
            exact += same_tree and set(ga) == set(gb) and all(la[p] == lb[p] for p in paths)
            universe = set().union(*la.values(), *lb.values()) if paths else set()
            for p in paths:
                for s in universe:
                    decisions.append((s in la[p], s in lb[p]))
        k = kappa(decisions)
        layers[layer] = {"examples": n, "exact_match": exact / n if n else None,
                         "kappa": round(k, 4) if k is not None else None, "decisions": len(decisions)}
    items = [{"id": eid, "annotators": [a["origin"].get("annotator"), b["origin"].get("annotator")],
              "same": a.get("tree") == b.get("tree") and a.get("groundings") == b.get("groundings")} for eid, a, b in pairs]
    return {"pairs": len(pairs), "layers": layers, "items": items}
