#!/usr/bin/env python3
# Copyright 2026 the agv-station authors. SPDX-License-Identifier: Apache-2.0
"""Draws a warehouse site map in ROS map_server format: a binary PGM and its YAML.

The layout scales with the site: outer walls, a loading dock of doors in the south wall with a
staging area in front, rows of back-to-back pallet racks running north-south with aisles between,
a cross aisle through the middle, pillars in the rack rows, an office room in the north-east
corner and an unmapped (unknown) mezzanine stair. Black (0) is occupied, white (254) free, grey
(205) unknown: map_server's own colours with occupied_thresh 0.65 and free_thresh 0.196.

    make_warehouse.py                                  # the shipped map, 60 m x 40 m at 5 cm
    make_warehouse.py --width 300 --height 200 --name site --out build/site_map
                                                       # the 24 M-cell site of the benchmark

The shipped files (sim/scenarios/maps/warehouse.{yaml,pgm}) are this script's output with the
defaults; regenerate them with it after a change. docs/maps.md describes the format.
"""
import argparse
import pathlib

OCCUPIED, FREE, UNKNOWN = 0, 254, 205

WALL_M = 0.3  # outer wall thickness
DOCK_DOOR_M = 3.5  # width of a dock door (a gap in the south wall)
DOCK_DOOR_EVERY_M = 12.0  # door spacing along the south wall
BUMPER_M = 0.3  # dock bumper blocks either side of a door
STAGING_M = 7.7  # depth of the staging area along the south wall (no racks)
NORTH_AISLE_M = 5.7  # depth of the cross aisle along the north wall
RACK_DEPTH_M = 2.4  # a back-to-back pair of 1.2 m pallet racks
AISLE_M = 3.0  # aisle between rack rows (a reach truck's working aisle)
CROSS_AISLE_M = 3.0  # the cross aisle through the middle of the rack rows
PILLAR_M = 0.4  # building columns, in the rack rows
PILLAR_EVERY_M = 12.0
OFFICE_W_M, OFFICE_H_M = 10.0, 5.4  # the office room in the north-east corner
OFFICE_WALL_M, OFFICE_DOOR_M = 0.15, 1.2
STAIR_M = 3.0  # the unmapped mezzanine stair (unknown), west of the office


class Image:
    """A grey image whose row 0 is the top, drawn in world metres (y up) from (0, 0)."""

    def __init__(self, width_m, height_m, resolution_m):
        self.res = resolution_m
        self.w = round(width_m / resolution_m)
        self.h = round(height_m / resolution_m)
        self.pixels = bytearray([FREE]) * (self.w * self.h)

    def rect(self, x0, y0, x1, y1, value):
        """Fills world rectangle [x0, x1) x [y0, y1), clipped to the image."""
        c0, c1 = max(0, round(x0 / self.res)), min(self.w, round(x1 / self.res))
        r0, r1 = max(0, round(y0 / self.res)), min(self.h, round(y1 / self.res))
        if c0 >= c1:
            return
        run = bytes([value]) * (c1 - c0)
        for r in range(r0, r1):
            top = self.h - 1 - r  # image row 0 is the top of the map
            self.pixels[top * self.w + c0 : top * self.w + c1] = run

    def pgm(self):
        return b"P5\n# agv-station warehouse map\n%d %d\n255\n" % (self.w, self.h) + self.pixels


def walls_and_dock(img, w, h):
    img.rect(0, 0, WALL_M, h, OCCUPIED)
    img.rect(w - WALL_M, 0, w, h, OCCUPIED)
    img.rect(0, h - WALL_M, w, h, OCCUPIED)
    img.rect(0, 0, w, WALL_M, OCCUPIED)
    x = DOCK_DOOR_EVERY_M
    while x + DOCK_DOOR_M / 2 < w - WALL_M:
        img.rect(x - DOCK_DOOR_M / 2, 0, x + DOCK_DOOR_M / 2, WALL_M, FREE)
        for side in (x - DOCK_DOOR_M / 2 - BUMPER_M, x + DOCK_DOOR_M / 2):
            img.rect(side, WALL_M, side + BUMPER_M, WALL_M + BUMPER_M, OCCUPIED)
        x += DOCK_DOOR_EVERY_M


def racks(img, w, h):
    y0, y1 = STAGING_M + WALL_M, h - WALL_M - NORTH_AISLE_M
    mid = (y0 + y1) / 2
    x = WALL_M + AISLE_M
    while x + RACK_DEPTH_M <= w - WALL_M - AISLE_M:
        img.rect(x, y0, x + RACK_DEPTH_M, mid - CROSS_AISLE_M / 2, OCCUPIED)
        img.rect(x, mid + CROSS_AISLE_M / 2, x + RACK_DEPTH_M, y1, OCCUPIED)
        x += RACK_DEPTH_M + AISLE_M
    # Pillars stand in the staging area and the aisles too, on a square grid.
    px = PILLAR_EVERY_M
    while px < w - WALL_M:
        py = PILLAR_EVERY_M
        while py < h - WALL_M:
            img.rect(px - PILLAR_M / 2, py - PILLAR_M / 2, px + PILLAR_M / 2, py + PILLAR_M / 2,
                     OCCUPIED)
            py += PILLAR_EVERY_M
        px += PILLAR_EVERY_M


def office_and_stair(img, w, h):
    x0, y0 = w - WALL_M - OFFICE_W_M, h - WALL_M - OFFICE_H_M
    t = OFFICE_WALL_M
    img.rect(x0, y0, x0 + t, h, OCCUPIED)
    img.rect(x0, y0, w, y0 + t, OCCUPIED)
    img.rect(x0 + 1.0, y0, x0 + 1.0 + OFFICE_DOOR_M, y0 + t, FREE)  # its door
    img.rect(x0 - 1.0 - STAIR_M, h - WALL_M - STAIR_M, x0 - 1.0, h - WALL_M, UNKNOWN)


def yaml_text(name, resolution_m):
    return (
        f"# agv-station warehouse site map (make_warehouse.py). Licence: Apache-2.0.\n"
        f"image: {name}.pgm\n"
        f"resolution: {resolution_m}\n"
        f"origin: [0.0, 0.0, 0.0]\n"
        f"negate: 0\n"
        f"occupied_thresh: 0.65\n"
        f"free_thresh: 0.196\n"
        f"mode: trinary\n"
    )


def main():
    here = pathlib.Path(__file__).resolve().parent
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--width", type=float, default=60.0, help="site width (m, x)")
    p.add_argument("--height", type=float, default=40.0, help="site depth (m, y)")
    p.add_argument("--resolution", type=float, default=0.05, help="m per pixel")
    p.add_argument("--name", default="warehouse", help="file name without extension")
    p.add_argument("--out", type=pathlib.Path, default=here, help="output folder")
    a = p.parse_args()
    img = Image(a.width, a.height, a.resolution)
    walls_and_dock(img, a.width, a.height)
    racks(img, a.width, a.height)
    office_and_stair(img, a.width, a.height)
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / f"{a.name}.pgm").write_bytes(img.pgm())
    (a.out / f"{a.name}.yaml").write_text(yaml_text(a.name, a.resolution))


if __name__ == "__main__":
    main()
