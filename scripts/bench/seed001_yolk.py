#!/usr/bin/env python3
"""Seed 001's yolk / embryo-centre method as a plain Python + OpenCV script: the baseline that
`microinject bench yolk-python` (issue 13 item 5) times the Rust pipeline against.

The steps of seed 001 Fig. 1a, with the parameters of `YolkParams::paper()`: mean gray (eq. 1),
Kapur's maximum-entropy threshold (eq. 2-9) on the inverted gray (bright-field: the specimen is
dark), an opening with a 5x5 square (Fig. 1a-v), the excessive dilation 9x9 x 11 (eq. 10-11) as
one 89x89 square, the largest particle (Fig. 1a-vii), HoughCircles in its box (dp 1.5, Canny 80,
votes 40, radii from the yolk diameter 300-900 um) and the largest circle (Fig. 1a-viii).

Usage: seed001_yolk.py FOLDER UM_PER_PX  ->  one JSON line per image on stdout
({"file", "found", "center_px", "ms"}), then {"median_ms": m, "frames": n}.
Run it with Debian's python3 and python3-opencv (OpenCV 4.6, the library the app links).
"""
import json
import math
import os
import sys
import time

import cv2
import numpy as np


def kapur(hist):
    total = hist.sum()
    hlnh = np.where(hist > 0, hist * np.log(np.maximum(hist, 1)), 0.0)
    c0 = np.cumsum(hist)
    s0 = np.cumsum(hlnh)
    c1 = total - c0
    s1 = hlnh.sum() - s0
    best, best_k = -math.inf, 255
    for k in range(256):
        if c0[k] <= 0 or c1[k] <= 0:
            continue
        h = math.log(c0[k]) - s0[k] / c0[k] + math.log(c1[k]) - s1[k] / c1[k]
        if h > best:
            best, best_k = h, k
    return best_k


def detect(bgr, um_per_px):
    gray = (bgr.astype(np.uint16).sum(axis=2) // 3).astype(np.uint8)
    contrast = 255 - gray
    hist = np.bincount(contrast.ravel(), minlength=256).astype(np.float64)
    k = kapur(hist)
    binary = np.where(contrast > k, 255, 0).astype(np.uint8)
    filtered = cv2.morphologyEx(binary, cv2.MORPH_OPEN, np.ones((5, 5), np.uint8))
    dilated = cv2.dilate(filtered, np.ones((89, 89), np.uint8))
    n, _, stats, _ = cv2.connectedComponentsWithStats(dilated)
    if n <= 1:
        return None
    label = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    x, y, w, h = stats[label, :4]
    roi = cv2.GaussianBlur(gray[y:y + h, x:x + w], (0, 0), 2.0)
    r_min = int(math.floor(150.0 / um_per_px))
    r_max = int(math.ceil(450.0 / um_per_px))
    circles = cv2.HoughCircles(roi, cv2.HOUGH_GRADIENT, 1.5, r_min,
                               param1=80, param2=40, minRadius=r_min, maxRadius=r_max)
    if circles is None:
        return None
    cx, cy, _ = max(circles[0], key=lambda c: c[2])
    return [float(cx) + x, float(cy) + y]


def main():
    folder, um_per_px = sys.argv[1], float(sys.argv[2])
    times = []
    for name in sorted(os.listdir(folder)):
        if not name.lower().endswith((".png", ".jpg", ".tif", ".bmp")):
            continue
        bgr = cv2.imread(os.path.join(folder, name), cv2.IMREAD_COLOR)
        if bgr is None:
            print(json.dumps({"file": name, "error": "unreadable"}))
            continue
        started = time.perf_counter()
        center = detect(bgr, um_per_px)
        ms = (time.perf_counter() - started) * 1e3
        times.append(ms)
        print(json.dumps({"file": name, "found": center is not None,
                          "center_px": center, "ms": round(ms, 2)}))
    times.sort()
    median = times[len(times) // 2] if times else float("nan")
    print(json.dumps({"median_ms": round(median, 2), "frames": len(times)}))


if __name__ == "__main__":
    main()
