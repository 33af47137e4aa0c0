"""The rows of docs/reachability.md from a `relscene bench agreement` folder: per plan, and top-down, over its piles.

Usage: python benchmarks/group_rows.py FOLDER [FOLDER ...]

Reads FOLDER/piles.jsonl (one validation document per pile). Per plan label: blocks removed (of the movable blocks),
blocks the replay moved (1 cm or 5 deg from the start), piles emptied, group steps (by size), blocks left by reason,
checks simulated (the physics check's trials) and the piles left non-empty with their blocks left; top-down alike.
"""

import collections
import json
import os
import sys


def rows(folder: str) -> dict:
    with open(os.path.join(folder, "piles.jsonl"), encoding="utf-8") as f:
        docs = [json.loads(line) for line in f]
    out = {}
    movable = sum(len(d["top_down"]["order"]) for d in docs)  # top-down takes every movable block
    for label in ["top_down", *docs[0]["plans"]]:
        acc = {"piles": len(docs), "movable": movable, "removed": 0, "moved": 0, "emptied": 0, "groups": collections.Counter(),
               "left": collections.Counter(), "refused_in_group": 0, "checks": 0, "nonempty": []}  # fmt: skip
        for d in docs:
            p = d["top_down"] if label == "top_down" else d["plans"][label]
            n = len(d["top_down"]["order"])
            acc["removed"] += len(p["order"])
            acc["moved"] += len(p["moved"])
            if len(p["order"]) == n:
                acc["emptied"] += 1
            else:
                acc["nonempty"].append((d["scene"], n - len(p["order"]), n))
            for s in p.get("steps", []):
                if len(s["remove"]) > 1:
                    acc["groups"][len(s["remove"])] += 1
            for r in p.get("left", {}).values():
                acc["left"][r["why"]] += 1
                acc["refused_in_group"] += r["why"] == "refused" and "with" in r
            acc["checks"] += p.get("physics_check", {}).get("trials", 0)
        out[label] = acc
    return out


def main():
    for folder in sys.argv[1:]:
        for label, a in rows(folder).items():
            groups = ", ".join(f"{v} of {k}" for k, v in sorted(a["groups"].items())) or "-"
            kinds = [
                "supports",
                "corridor",
                "support-cycle",
                "refused",
                *sorted(set(a["left"]) - {"supports", "corridor", "support-cycle", "refused"}),
            ]
            left = " / ".join(f"{k} {a['left'][k]}" for k in kinds)
            print(f"{folder} {label}: removed {a['removed']} / {a['movable']} ({100 * a['removed'] / a['movable']:.1f} %), "
                  f"moved {a['moved']}, emptied {a['emptied']} of {a['piles']}, groups {sum(a['groups'].values())} ({groups}), "
                  f"left: {left} (refused only in a group {a['refused_in_group']}), checks {a['checks']}")  # fmt: skip
            if label != "top_down":
                print("  non-empty:", " ".join(f"{s} ({k} of {n} left)" for s, k, n in a["nonempty"]))


if __name__ == "__main__":
    main()
