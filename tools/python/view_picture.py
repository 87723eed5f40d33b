#!/usr/bin/env python3
"""Draws one moment of a trace's Foxglove view as an SVG, top down.

What Foxglove's 3D panel shows of the view's channels (display frame
`field`, seen from above): the field scene, the fused and the true pose,
the uncertainty scene and the detections, each the newest message at or
before --at seconds into the trace. Reads the trace with the `mcap` package;
draws only the primitives the view uses (line strips and lists, texts,
spheres, the ground cube).

    view_picture.py run.mcap --at 5 --output view.svg
"""

import argparse
import json
import math

from mcap.reader import make_reader

TOPICS = ("/foxglove/field", "/foxglove/pose", "/foxglove/truth",
          "/foxglove/pose_uncertainty", "/foxglove/detections")


def rgb(c, alpha=True):
    r, g, b = (round(255 * c[k]) for k in ("r", "g", "b"))
    a = c.get("a", 1.0) if alpha else 1.0
    return f"rgba({r},{g},{b},{a})"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("trace")
    ap.add_argument("--at", type=float, default=5.0, help="seconds into the trace")
    ap.add_argument("--output", required=True)
    a = ap.parse_args()

    newest, start = {}, None
    with open(a.trace, "rb") as f:
        for _, channel, m in make_reader(f).iter_messages(topics=list(TOPICS)):
            start = m.log_time if start is None else min(start, m.log_time)
            if channel.topic != "/foxglove/field" and m.log_time - start > a.at * 1e9:
                continue
            newest[channel.topic] = json.loads(m.data)
    field = newest["/foxglove/field"]["entities"][0]
    ground = field["cubes"][0]["size"]
    w, h, s = ground["x"], ground["y"], 60.0  # metres, pixels per metre
    X = lambda x: (x + w / 2) * s  # noqa: E731
    Y = lambda y: (h / 2 - y) * s  # noqa: E731
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w * s:.0f}" height="{h * s:.0f}">',
           f'<rect width="100%" height="100%" fill="{rgb(field["cubes"][0]["color"])}"/>']

    def lines(entity):
        for ln in entity.get("lines", []):
            pts = [(X(p["x"]), Y(p["y"])) for p in ln["points"]]
            style = f'stroke="{rgb(ln["color"])}" stroke-width="{ln["thickness"] * s:.1f}" fill="none"'
            if ln["type"] == 2:  # line list: pairs
                for (x0, y0), (x1, y1) in zip(pts[::2], pts[1::2]):
                    out.append(f'<line x1="{x0:.1f}" y1="{y0:.1f}" x2="{x1:.1f}" y2="{y1:.1f}" {style}/>')
            else:
                d = " ".join(f"{x:.1f},{y:.1f}" for x, y in pts)
                out.append(f'<polyline points="{d}" {style}/>')

    def texts(entity):
        for t in entity.get("texts", []):
            p = t["pose"]["position"]
            out.append(f'<text x="{X(p["x"]):.1f}" y="{Y(p["y"]):.1f}" font-family="sans-serif" '
                       f'font-size="{t["font_size"] * s:.0f}" text-anchor="middle" '
                       f'dominant-baseline="middle" fill="{rgb(t["color"])}">{t["text"]}</text>')

    def arrow(pose, color):
        p, q = pose["pose"]["position"], pose["pose"]["orientation"]
        th = 2 * math.atan2(q["z"], q["w"])
        x0, y0 = X(p["x"]), Y(p["y"])
        x1, y1 = x0 + 0.5 * s * math.cos(th), y0 - 0.5 * s * math.sin(th)
        out.append(f'<line x1="{x0:.1f}" y1="{y0:.1f}" x2="{x1:.1f}" y2="{y1:.1f}" '
                   f'stroke="{color}" stroke-width="4" marker-end="url(#head)"/>')

    out.append('<defs><marker id="head" markerWidth="4" markerHeight="4" refX="2" refY="2" '
               'orient="auto"><path d="M0,0 L4,2 L0,4 z" fill="context-stroke"/></marker></defs>')
    lines(field)
    texts(field)
    for e in newest.get("/foxglove/detections", {"entities": [{}]})["entities"]:
        for sp in e.get("spheres", []):
            p = sp["pose"]["position"]
            out.append(f'<circle cx="{X(p["x"]):.1f}" cy="{Y(p["y"]):.1f}" '
                       f'r="{sp["size"]["x"] * s / 2:.1f}" fill="{rgb(sp["color"])}"/>')
        texts(e)
    if "/foxglove/truth" in newest:
        arrow(newest["/foxglove/truth"], "rgba(255,255,255,0.8)")
    if "/foxglove/pose" in newest:
        arrow(newest["/foxglove/pose"], "rgb(51,230,255)")
    for e in newest.get("/foxglove/pose_uncertainty", {"entities": []})["entities"]:
        lines(e)
        texts(e)
    out.append("</svg>")
    with open(a.output, "w") as f:
        f.write("\n".join(out) + "\n")
    print(f"view_picture: {a.output}: the view {a.at} s into {a.trace}")


if __name__ == "__main__":
    main()
