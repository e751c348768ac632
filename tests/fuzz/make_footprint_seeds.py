#!/usr/bin/env python3
"""Writes the seed inputs of fuzz_footprints (corpus/fuzz_footprints/seed_*), encoded as FuzzedDataProvider reads
them: fuzz_footprints.cpp consumes only integers and floating-point values, which FuzzedDataProvider takes from the
END of the input, most significant byte first. So the values are listed in consumption order and the bytes reversed.
Coordinates are local metres over the 80 m x 80 m terrain of the harness (0..80 inside, -10..90 representable)."""
import os
import struct

EXTENT = 80.0


class Seed:
    def __init__(self):
        self.consumed = []

    def u8(self, v):
        self.consumed.append(v & 0xFF)

    def u16(self, v):
        self.consumed += [(v >> 8) & 0xFF, v & 0xFF]

    def prob(self, p):  # ConsumeProbability<double>: a uint64 over its maximum
        v = min(int(round(p * (2**64 - 1))), 2**64 - 1)
        self.consumed += list(struct.pack(">Q", v))

    def in_range(self, lo, hi, x):
        self.prob((x - lo) / (hi - lo))

    def coord(self, local):  # lattice coordinate, see coordinate() in fuzz_footprints.cpp
        self.u16(int(round((local + 10.0) / (EXTENT + 20.0) * 65535)))

    def data(self):
        return bytes(reversed(self.consumed))


def seed(footprints, base=50.0, slope=(0.0, 0.0), void=255, options=0):
    s = Seed()
    s.in_range(-100.0, 3000.0, base)
    s.in_range(-1.0, 1.0, slope[0])
    s.in_range(-1.0, 1.0, slope[1])
    s.u8(void)
    s.u8(options)
    s.u8(len(footprints) - 1)
    for rings, height in footprints:
        s.u8(len(rings) - 1)  # mode: ring count - 1, lattice coordinates, height in [0.5, 60]
        for ring in rings:
            s.u8(len(ring))
            for x, y in ring:
                s.coord(x)
                s.coord(y)
        s.in_range(0.5, 60.0, height)
    return s.data()


def square(x0, y0, x1, y1):
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


seeds = {
    "square": seed([([square(20, 20, 40, 40)], 10)]),
    "touching_two_heights": seed([([square(20, 20, 30, 40)], 10), ([square(30, 20, 45, 40)], 18)]),
    "courtyard": seed([([square(10, 10, 50, 50), list(reversed(square(20, 20, 40, 40)))], 12)]),
    "overlapping": seed([([square(20, 20, 40, 40)], 10), ([square(35, 35, 60, 60)], 25)], slope=(0.2, -0.1)),
    "crossing_border": seed([([square(70, 30, 95, 50)], 8)]),
    "outside_no_clip": seed([([square(70, 30, 95, 50)], 8)], options=1),
    "bowtie_fail": seed([([[(10, 10), (30, 30), (30, 10), (10, 30)]], 6)], options=2),
    "l_shape_on_void": seed([([[(12, 12), (42, 12), (42, 22), (22, 22), (22, 42), (12, 42)]], 15)], void=4 * 17 + 4),
    "terrace_row": seed([([square(10 + 8 * i, 60, 18 + 8 * i, 70)], 6 + 2 * i) for i in range(6)], base=-30),
    "on_grid_lines": seed([([square(15, 15, 35, 35)], 9), ([square(35, 15, 55, 35.001)], 9)]),
}

out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "corpus", "fuzz_footprints")
os.makedirs(out, exist_ok=True)
for name, data in seeds.items():
    with open(os.path.join(out, "seed_" + name), "wb") as f:
        f.write(data)
