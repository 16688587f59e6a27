#!/usr/bin/python3
"""The straightforward coverage pipeline as one Python script with OpenCV: the yardstick that
`coverd measure` is timed against (issue 4). Per frame: cvtColor, absdiff, threshold,
warpPerspective (nearest neighbour, with the matrix coverd uses: equation 7 of the seed paper
times the map-pixel-to-unit-square scaling), bitwise_or, countNonZero. Prints one JSON object:
A_t, A_o, A_r, C, frames and wall_s (decoding included).

  measure_baseline.py --video FILE --reference FILE --config FILE

Needs Debian's python3-opencv (and so python3-numpy); run it with /usr/bin/python3."""

import argparse
import json
import sys
import time

import cv2
import numpy as np


def square_to_quad(c):
    """Equation (7): the unit square to the quadrilateral c[0..3]."""
    (x0, y0), (x1, y1), (x2, y2), (x3, y3) = c
    dx1, dy1 = x1 - x2, y1 - y2
    dx2, dy2 = x3 - x2, y3 - y2
    dx3, dy3 = x0 - x1 + x2 - x3, y0 - y1 + y2 - y3
    den = dx1 * dy2 - dy1 * dx2
    a31 = (dx3 * dy2 - dy3 * dx2) / den
    a32 = (dx1 * dy3 - dy1 * dx3) / den
    return np.array([[x1 - x0 + a31 * x1, x3 - x0 + a32 * x3, x0],
                     [y1 - y0 + a31 * y1, y3 - y0 + a32 * y3, y0],
                     [a31, a32, 1.0]])


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--video", required=True)
    ap.add_argument("--reference", required=True)
    ap.add_argument("--config", required=True)
    args = ap.parse_args()

    t0 = time.perf_counter()
    with open(args.config) as f:
        camera = json.load(f).get("camera", {})
    corners = camera["corners"]
    map_w, map_h = camera.get("map_size", [512, 512])
    threshold = camera.get("threshold", 127)
    polarity = camera.get("polarity", "absolute")
    # coverd leaves out a frame that differs over more of the map than this (a light, the exposure).
    change_limit = int(map_w * map_h * camera.get("max_change_percent", 10) / 100.0)
    scale = np.array([[1.0 / map_w, 0.0, 0.5 / map_w],
                      [0.0, -1.0 / map_h, 1.0 - 0.5 / map_h],
                      [0.0, 0.0, 1.0]])
    to_frame = square_to_quad(corners) @ scale
    flags = cv2.INTER_NEAREST | cv2.WARP_INVERSE_MAP

    reference = cv2.imread(args.reference, cv2.IMREAD_COLOR)
    if reference is None:
        sys.exit(f"{args.reference}: cannot read the reference image")
    ref_grey = cv2.cvtColor(reference, cv2.COLOR_BGR2GRAY)
    deskewed = cv2.warpPerspective(reference, to_frame, (map_w, map_h), flags=flags).astype(np.int32)
    b, g, r = deskewed[..., 0], deskewed[..., 1], deskewed[..., 2]
    other = np.maximum(b, g)
    obstacles = ((r - other >= 50) & (5 * r >= 8 * other)).astype(np.uint8) * 255
    free = cv2.bitwise_not(obstacles)
    a_t = map_w * map_h
    a_o = cv2.countNonZero(obstacles)

    capture = cv2.VideoCapture(args.video, cv2.CAP_FFMPEG)
    if not capture.isOpened():
        sys.exit(f"{args.video}: cannot read the video")
    covered = np.zeros((map_h, map_w), np.uint8)
    frames = 0
    rejected = 0
    a_r = 0
    while True:
        ok, frame = capture.read()
        if not ok:
            break
        grey = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
        if polarity == "darker":
            diff = cv2.subtract(ref_grey, grey)
        elif polarity == "lighter":
            diff = cv2.subtract(grey, ref_grey)
        else:
            diff = cv2.absdiff(grey, ref_grey)
        _, binary = cv2.threshold(diff, threshold, 255, cv2.THRESH_BINARY)
        warped = cv2.warpPerspective(binary, to_frame, (map_w, map_h), flags=flags)
        frames += 1
        if cv2.countNonZero(warped) > change_limit:
            rejected += 1
            continue
        covered = cv2.bitwise_or(covered, warped)
        a_r = cv2.countNonZero(cv2.bitwise_and(covered, free))
    c = 100.0 * a_r / (a_t - a_o) if a_t > a_o else None
    print(json.dumps({"A_t": a_t, "A_o": a_o, "A_r": a_r, "C": c, "frames": frames,
                      "rejected_frames": rejected, "wall_s": time.perf_counter() - t0}))


if __name__ == "__main__":
    main()
