#!/usr/bin/env python3
"""Answers the queries of a running alfd ([oracle] kind = "file-exchange", dir = DIR):
    python3 docs/file_exchange_client.py DIR
Navigation: a straight 8-connected path; skill labels: "yes". Replace answer() with
your robot, planner or person. Protocol and schemas: docs/guide.md, docs/schemas/."""
import json, os, sys, time
from pathlib import Path

def answer(q):  # -> (answer file name, text), or None to leave the query to someone else
    if q["domain"] == "navigation":
        (r, c), (gr, gc) = [(q["query"][k]["row"], q["query"][k]["col"]) for k in ("start", "goal")]
        path = [[r, c]]
        while (r, c) != (gr, gc):  # one step towards the goal: one of the 8 neighbours
            r, c = r + (gr > r) - (gr < r), c + (gc > c) - (gc < c)
            path.append([r, c])
        return q["answer_files"][0], json.dumps({"path": path})
    if "Label" in q["query"]:
        return q["answer_files"][0], json.dumps({"label": True})
    return None  # Demonstration / Correction: write CSV "t,<dims>" rows from your recording

folder = Path(sys.argv[1])
while True:
    for f in sorted(folder.glob("*.query.json")):
        q = json.loads(f.read_text())  # alfd writes it atomically: always whole
        if not any((folder / n).exists() for n in q["answer_files"]) and (a := answer(q)):
            tmp = folder / (a[0] + ".tmp")
            tmp.write_text(a[1])
            os.replace(tmp, folder / a[0])  # atomic: alfd never sees half a file
    time.sleep(0.02)
