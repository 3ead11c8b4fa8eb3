#!/usr/bin/env python3
"""Writes docs/paper_curves.json: the paper's learning curves (Pong et al. 2018, Fig. 2-3) at
the env steps their evaluations had actually taken.

  docs/tools/make_paper_curves.py POINTS WINDOWS [--images DIR] [--out docs/paper_curves.json]
  e.g. docs/tools/make_paper_curves.py DIGITISED/fig2_points.json \\
           DIGITISED/fig2_windows.json   (the digitised points beside the authors' figure PNGs)

POINTS (fig2_points.json) holds the digitised points that the plots draw, per figure, at the
figure's own x; WINDOWS (fig2_windows.json) the window ranges and the window means read at
that x. DIR (default: beside POINTS) holds the authors' figure images as PNG
(jcoreyes/erl@7bc11b74 results/iclr2018/<name>.jpg, converted), which are read again here at
every evaluation to average the windows at matched steps. Standard library only.

The authors' plot scripts (experiments/state_distance/iclr2018/*_results.py) draw each logged
row against np.arange(len(rows)), and each row is the evaluation run after an epoch of env
steps. So the figure's x = k is the policy after k + 1 epochs: every x moves by one epoch
(1000 steps; Fig. 3a's epochs are 100 steps), and a window [lo, hi] of env steps averages the
figure's evaluations lo - 1 .. hi - 1. As its own check, the reading is also averaged over the
old (unshifted) windows: it prints every cell more than 0.05 from WINDOWS, and the largest
difference, which the "source" text quotes.
"""
import argparse
import colorsys
import json
import os
import re
import struct
import sys
import zlib

# per figure: image, two x ticks and two y ticks as (pixel, value), the legend box to mask
# (x0, y0, x1, y1), evaluations in the plot, the epoch in thousands of env steps, whether to
# read the TDM band; pixels measured on the 640x480 images (axes box x 80-576, y 58-427)
FIGURES = {
    "reacher": ("reacher", (103, 0, 558, 100), (415, 0.0, 97, 1.2), (426, 188, 569, 297), 100, 1, False),
    "pusher": ("pusher", (103, 0, 558, 100), (382, 0.2, 60, 1.6), (426, 188, 569, 297), 100, 1, True),
    "cheetah": ("cheetah", (103, 0, 558, 100), (421, 0.0, 88, 4.0), (426, 65, 569, 173), 100, 1, True),
    "ant_position": ("ant-max-distance-6", (103, 0, 554, 1000), (380, 2.0, 57, 5.0), (88, 311, 229, 420), 1000, 1, False),
    "ant_pos_vel": ("ant-pos-and-vel", (103, 0, 555, 300), (396, 0.01, 94, 0.06), (426, 65, 569, 173), 300, 1, False),
    "sawyer": ("sawyer", (103, 0, 572, 50), (415, 0.0, 99, 0.6), (479, 65, 568, 111), 49, 1, False),
}
EPOCH_K_STEPS = {"vectorized_vs_scalar_reacher": 0.1}  # every other figure: 1
WINDOW_KEYS = {"reacher": "reacher", "pusher": "pusher", "cheetah": "half-cheetah",
               "ant_position": "ant position", "ant_pos_vel": "ant pos+vel", "sawyer": "sawyer"}
COLOURS = {"TDM": "blue", "DDPG": "orange", "HER": "green", "DDPG-Sparse": "red", "Model-Based": "purple"}
TOP, BOTTOM = 59, 426  # rows inside the axes box


def read_png(path):
    """rows of (r, g, b) of an 8-bit palette or RGB(A) PNG, not interlaced"""
    data = open(path, "rb").read()
    pos, idat, palette = 8, b"", None
    while pos < len(data):
        n, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + n]
        pos += 12 + n
        if kind == b"IHDR":
            width, height, depth, ctype, _, _, interlace = struct.unpack(">IIBBBBB", body)
            if depth != 8 or interlace or ctype not in (2, 3, 6):
                sys.exit(f"{path}: PNG depth {depth}, colour type {ctype}, interlace {interlace} not handled")
        elif kind == b"PLTE":
            palette = [tuple(body[i:i + 3]) for i in range(0, n, 3)]
        elif kind == b"IDAT":
            idat += body
    raw, bpp = zlib.decompress(idat), {2: 3, 3: 1, 6: 4}[ctype]
    stride, rows, prev, i = width * bpp, [], bytearray(width * bpp), 0
    for _ in range(height):
        kind, line = raw[i], bytearray(raw[i + 1:i + 1 + stride])
        i += 1 + stride
        for x in range(stride):
            a = line[x - bpp] if x >= bpp else 0
            b, c = prev[x], (prev[x - bpp] if x >= bpp else 0)
            if kind == 1:
                line[x] = (line[x] + a) & 255
            elif kind == 2:
                line[x] = (line[x] + b) & 255
            elif kind == 3:
                line[x] = (line[x] + (a + b) // 2) & 255
            elif kind == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[x] = (line[x] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(line)
        prev = line
    if ctype == 3:
        return [[palette[v] for v in r] for r in rows]
    return [[tuple(r[x * bpp:x * bpp + 3]) for x in range(width)] for r in rows]


def colour(p):
    """which matplotlib tab10 line colour the pixel belongs to (None: background, bands, text);
    the images went through JPEG, so hues and saturations are ranges"""
    h, s, v = colorsys.rgb_to_hsv(*[c / 255 for c in p])
    h *= 360
    if v > 0.97 or s < 0.25:
        return None
    if 185 <= h <= 225 and s > 0.45:
        return "blue"
    if 18 <= h <= 35 and s > 0.55 and v > 0.8:
        return "orange"
    if 100 <= h <= 140 and s > 0.35:
        return "green"
    if (h <= 10 or h >= 350) and s > 0.6:
        return "red"
    if 255 <= h <= 295 and v < 0.8:
        return "purple"
    return None


def digitise(img, spec):
    """{colour: [value at each evaluation, or None where the line is hidden]}; returns also the
    pixel row per evaluation and the column, for the band"""
    _, (xp0, xv0, xp1, xv1), (yp0, yv0, yp1, yv1), (lx0, ly0, lx1, ly1), n, _, _ = spec
    step = (xp1 - xp0) / (xv1 - xv0)  # pixels per evaluation
    reach = min(2, int(step / 1.5 + 1e-9))  # columns tried either side where a line is hidden
    columns, last = {}, {}

    def clusters(x):  # {colour: [[rows], ...]}: runs of one colour at most 12 px apart
        if x not in columns:
            found = {}
            for y in range(TOP, BOTTOM + 1):
                c = None if lx0 <= x <= lx1 and ly0 <= y <= ly1 else colour(img[y][x])
                if c:
                    runs = found.setdefault(c, [])
                    if runs and y - runs[-1][-1] <= 12:
                        runs[-1].append(y)
                    else:
                        runs.append([y])
            columns[x] = found
        return columns[x]

    def middle(rows):
        k = len(rows)
        return rows[k // 2] if k % 2 else (rows[k // 2 - 1] + rows[k // 2]) / 2

    def rows_at(x0):  # the middle row of each colour's biggest cluster; a tie goes to the one
        # nearest that colour's last reading
        out = {}
        for dx in sorted(range(-reach, reach + 1), key=abs):
            for c, runs in clusters(x0 + dx).items():
                if c not in out:
                    big = max(map(len, runs))
                    tied = [r for r in runs if len(r) == big]
                    out[c] = middle(min(tied, key=lambda r: abs(middle(r) - last.get(c, middle(r)))))
        return out

    values, rows = {}, {}
    for k in range(n):
        px = xp0 + (k - xv0) * step
        if step >= 1:
            at = rows_at(round(px))
        else:  # several evaluations per pixel column: between the two columns
            a, b, t = rows_at(int(px)), rows_at(int(px) + 1), px - int(px)
            at = {c: (1 - t) * a[c] + t * b[c] for c in a if c in b}
        for c, y in at.items():
            last[c] = y
            rows.setdefault(c, [None] * n)[k] = (round(px), y)
            values.setdefault(c, [None] * n)[k] = yv0 + (y - yp0) * (yv1 - yv0) / (yp1 - yp0)
    return values, rows


def band_half_width(img, spec, rows):
    """per evaluation, half the height of the shaded band around a line, in y units: from the
    line to the band's edge (two white pixels), on the shorter side, since a neighbouring band
    or line only lengthens a side"""
    yp0, yv0, yp1, yv1 = spec[2]
    scale = abs((yv1 - yv0) / (yp1 - yp0))
    white = lambda p: min(p) >= 244
    out = []
    for at in rows:
        if at is None:
            out.append(None)
            continue
        x, yc = at
        sides = []
        for d in (-1, 1):
            y = round(yc)
            while TOP < y < BOTTOM and not (white(img[y][x]) and white(img[y + d][x])):
                y += d
            sides.append(abs(y - yc) - 0.5)
        out.append(min(sides) * scale)
    return out


def window_mean(values, lo, hi, epoch):
    """mean of the evaluations after lo..hi thousand env steps (None: fewer than half seen)"""
    ks = [k for k in range(len(values)) if lo - 1e-9 <= (k + 1) * epoch <= hi + 1e-9]
    seen = [values[k] for k in ks if values[k] is not None]
    return sum(seen) / len(seen) if ks and 2 * len(seen) >= len(ks) else None


def dump(obj):
    """json with one space per level and every list of numbers on one line"""
    text = json.dumps(obj, indent=1)
    return re.sub(r"\[[-0-9.e,\snul]*\]", lambda m: re.sub(r"\s+", " ", m.group(0)).replace("[ ", "[").replace(" ]", "]"), text)


SOURCE = (
    "The authors' figure images of Pong et al. 2018 (Fig. 2-3; jcoreyes/erl@7bc11b74 results/iclr2018/), "
    "read by colour (matplotlib tab10 lines, axes from the tick marks, legend boxes masked); accuracy about "
    "+-0.02 (reacher, pusher, Sawyer) and +-0.05 (cheetah, ant). x_k_steps: the env steps, in thousands, the "
    "evaluated policy had taken. The authors' plot scripts (experiments/state_distance/iclr2018/*_results.py "
    "at that commit) draw each logged row against np.arange(len(rows)), and each row is the evaluation run "
    "after an epoch of 1000 env steps, so the figure's point at x = k is the policy after (k+1)*1000 steps: "
    "every figure's x is the figure's x + 1 here (Fig. 3a, whose epochs are 100 steps: + 0.1; the Sawyer's "
    "epochs are taken to be 1000 steps like the rest). The ant curves (Fig. 2d, 2e) are also smoothed by a "
    "sliding mean over several evaluations in their plot scripts, which puts them about 0.5k later still "
    "(about 1.5k in all); the shift leaves that lag in. \"curves\": a "
    "subsample of each figure for plotting, null where the line is hidden. \"windows\": for each window "
    "[lo, hi] of env steps in thousands, inclusive, the mean of the curve over every evaluation whose policy "
    "had taken lo..hi thousand steps (the figure's x = lo-1 .. hi-1), the images read again at every "
    "evaluation; null where under half of a window's evaluations are visible. The [0, 1] window holds only "
    "the paper's first evaluation, after 1k steps: the paper has none before training. Read the same way over "
    "the figure's own x (the windows before this shift), the images give the earlier window means within "
    "{tdm_diff:.3f} for TDM and {all_diff:.2f} for any curve (the worst where lines overlap). \"se\" (TDM; pusher, "
    "cheetah): the paper's own standard error, from the shaded band, which the plot scripts draw at "
    "mean +- np.std over the 3 seeds: the band's half-height on its side not covered by another band, over "
    "sqrt(2) (the sample std over sqrt(3)), averaged over the window's evaluations, which bounds the SE of the "
    "window mean from above; about +-0.02 (cheetah +-0.05). Each curve is a mean over 3 seeds (the "
    "reacher's TDM pools exploration variants), and each TDM curve the best configuration of the authors' grid. Made by docs/tools/make_paper_curves.py from the digitised "
    "points (fig2_points.json), the windows (fig2_windows.json) and the figure images."
)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("points")
    p.add_argument("windows")
    p.add_argument("--images", default="")
    p.add_argument("--out", default=os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(
        os.path.abspath(__file__)))), "docs", "paper_curves.json"))
    a = p.parse_args()
    points = json.load(open(a.points))
    windows = json.load(open(a.windows))
    images = a.images or os.path.dirname(os.path.abspath(a.points))

    figures, tdm_diff, all_diff = {}, 0.0, 0.0
    for key, fig in points.items():
        epoch = EPOCH_K_STEPS.get(key, 1)
        out = {"x_k_steps": [round(x + epoch, 3) for x in fig["x_k_steps"]], "curves": fig["curves"]}
        if key in FIGURES:
            spec = FIGURES[key]
            old = next(v for k, v in windows.items() if k.startswith(WINDOW_KEYS[key]))
            img = read_png(os.path.join(images, spec[0] + ".png"))
            values, rows = digitise(img, spec)
            digits = 4 if key == "ant_pos_vel" else 3
            means, se = {}, {}
            for name, old_means in old["means"].items():
                v = values.get(COLOURS[name], [None] * spec[4])
                means[name] = [None if m is None else round(m, digits)
                               for m in (window_mean(v, lo, hi, epoch) for lo, hi in old["windows_k_steps"])]
                # the check: the same images over the windows as they were (figure x = lo..hi)
                for (lo, hi), was in zip(old["windows_k_steps"], old_means):
                    now = window_mean(v, lo + epoch, hi + epoch, epoch)
                    if was is not None and now is not None:
                        all_diff = max(all_diff, abs(now - was))
                        if name == "TDM":
                            tdm_diff = max(tdm_diff, abs(now - was))
                        if abs(now - was) > 0.05:
                            print(f"{key} {name} [{lo}, {hi}]: {now:.3f} read, {was} before", file=sys.stderr)
                if name == "TDM" and spec[6]:
                    sd = band_half_width(img, spec, rows["blue"])
                    se[name] = [None if s is None else round(s / 2 ** 0.5, 3)
                                for s in (window_mean(sd, lo, hi, epoch) for lo, hi in old["windows_k_steps"])]
            out["windows"] = {"k_steps": old["windows_k_steps"], "means": means}
            if se:
                out["windows"]["se"] = se
        figures[key] = out
    print(f"the images over the old windows: within {tdm_diff:.3f} (TDM), {all_diff:.3f} (all) of {a.windows}",
          file=sys.stderr)
    with open(a.out, "w") as f:
        f.write(dump({"source": SOURCE.format(tdm_diff=tdm_diff, all_diff=all_diff), "figures": figures}) + "\n")
    print(f"wrote {a.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
