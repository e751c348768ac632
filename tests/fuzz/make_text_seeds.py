#!/usr/bin/env python3
"""Writes the hand-made seeds of the harnesses added in session 7 (fuzz_antenna, fuzz_trajectory, fuzz_osm_tags,
fuzz_options) into corpus/<harness>/seed_*. Small valid files of each format and a few near misses; CC0. The
binary seeds of fuzz_work_units are written by the harness itself (UMBRA_FUZZ_WRITE_SEEDS=DIR)."""
import math, os, struct

HERE = os.path.dirname(os.path.abspath(__file__))


def put(harness, name, data):
    d = os.path.join(HERE, "corpus", harness)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data.encode() if isinstance(data, str) else data)


# ---- fuzz_antenna: CSV grids and MSI files
rows = []
for t in (0, 45, 90, 135, 180):
    for p in (0, 90, 180, 270):
        a = math.sin(math.radians(t)) * 1.2247
        rows.append("%g,%g,%.6f,0,0,%.3f" % (t, p, a, 0.01 * p / 90))
put("fuzz_antenna", "seed_complex.csv", "# dipole-like\ntheta_deg,phi_deg,e_theta_re,e_theta_im,e_phi_re,e_phi_im\n" + "\n".join(rows) + "\n")
put("fuzz_antenna", "seed_gain.csv", "theta_deg, phi_deg, gain_theta_dbi, phase_theta_deg, gain_phi_dbi, phase_phi_deg\n"
    "0,0,3,90,-inf,0\n0,180,3,90,-inf,0\n90,0,5,0,-3,45\n90,180,-2,10,-inf,0\n180,0,3,90,-inf,0\n180,180,3,90,-inf,0\r\n")
put("fuzz_antenna", "seed_missing_node.csv", "theta_deg,phi_deg,e_theta_re,e_theta_im,e_phi_re,e_phi_im\n0,0,1,0,0,0\n0,180,1,0,0,0\n180,0,1,0,0,0\n")
h = "".join("%d %.2f\n" % (a, min(40, (a if a <= 180 else 360 - a) * 0.2)) for a in range(0, 360, 10))
v = "".join("%d %.2f\n" % (a, min(30, abs(math.sin(math.radians(a))) * 25)) for a in range(0, 360, 15))
put("fuzz_antenna", "seed_sector.msi", "NAME sector 65\nMAKE umbra\nFREQUENCY 3500 MHz\nH_WIDTH 65\nGAIN 17.5 dBi\nTILT ELECTRICAL\n"
    "POLARIZATION +45\nCOMMENT hand-made\nHORIZONTAL 36\n" + h + "VERTICAL 24\n" + v)
put("fuzz_antenna", "seed_dbd.msi", "omni 2 GHz\nGAIN 10\nPOLARIZATION V\nHORIZONTAL 1\n0 0\nVERTICAL 2\n0 0\n180 20\n")
put("fuzz_antenna", "seed_short.msi", "NAME a\nGAIN 1 dBi\nHORIZONTAL 3\n0 0\n180 20\n")

# ---- fuzz_trajectory: byte 0 picks CSV (0), GPX (1: first point as start, 2: given start), polyline (3)
put("fuzz_trajectory", "seed_csv_seconds", "\x00# drive\ntime,x,y,z\n0,320000,130000,1.5\n1,320010,130000,1.5\n2.5,320020,130005,1.6\n")
put("fuzz_trajectory", "seed_csv_iso", "\x00t, name, X, Y\n2012-10-31T10:00:00Z,a,320000,130000\n2012-10-31T10:00:00.5Z,\"b,c\",320001,130000\n"
    "2012-10-31 10:00:02,d,320003,130001\n")
put("fuzz_trajectory", "seed_csv_bad_order", "\x00time_s,y,x\n0,1,2\n0,1,3\n")
gpx = """<?xml version="1.0" encoding="UTF-8"?>
<gpx version="1.1" creator="umbra" xmlns="http://www.topografix.com/GPX/1/1">
<!-- a walk -->
<trk><name>walk</name><trkseg>
<trkpt lat="51.0630" lon="-3.1160"><ele>60</ele><time>2012-10-31T10:00:00Z</time></trkpt>
<trkpt lat='51.0631' lon='-3.1158'><time><![CDATA[2012-10-31T10:00:05Z]]></time></trkpt>
<gpx:trkpt lon="-3.1156" lat="51.0632"><gpx:time>2012-10-31T10:00:10.25Z</gpx:time></gpx:trkpt>
</trkseg></trk></gpx>
"""
put("fuzz_trajectory", "seed_gpx_track", "\x01" + gpx)
put("fuzz_trajectory", "seed_gpx_track_start", "\x02" + gpx)
put("fuzz_trajectory", "seed_gpx_route", "\x01<gpx><rte><rtept lat=\"10\" lon=\"20\"><time>2012-10-31T10:00:00Z</time></rtept>"
    "<rtept lat=\"10.001\" lon=\"20\"><time>2012-10-31T10:01:00Z</time></rtept></rte></gpx>")
# Polyline: FuzzedDataProvider reads integral values from the end of the data, floats too; any bytes are a seed.
put("fuzz_trajectory", "seed_polyline_a", b"\x03" + bytes(range(0, 64)))
put("fuzz_trajectory", "seed_polyline_b", b"\x03" + bytes([7, 200, 13, 99, 1, 0, 0, 0, 255, 128, 64, 32] * 6))

# ---- fuzz_osm_tags: the text, then (FuzzedDataProvider) the attribute values
for name, text in [("hstore", '"building"=>"yes", "height"=>"12 m", "roof:levels"=>NULL, "name"=>"a \\"b\\" \\\\ c"'),
                   ("feet_inches", "40'6\""), ("levels", "3"), ("comma", "12,5"), ("exponent", "1e+30 m"),
                   ("feet", "40 ft"), ("negative", "-5"), ("bad_hstore", '"a"=>"b" "c"=>"d"')]:
    put("fuzz_osm_tags", "seed_" + name, text)
put("fuzz_osm_tags", "seed_attrs", b"\x01\x02\x00\x01\x02" + b"12 m\\" + b"3\\" + b"2.5\\" + b'"height"=>"7"\\' + bytes(range(40)))

# ---- fuzz_options
for name, text in [("memory_g", "8G"), ("memory_frac", "1.5tib"), ("memory_bad", "12X"), ("iso", "2012-10-31T10:00:00.25Z"),
                   ("iso_space", "2012-02-29 23:59:59.9999999999"), ("ecef", "3980000,-200000,4960000:SITE"),
                   ("geo", "19.2:ASTRA"), ("geo_west", "-75"), ("azel", "120,35,2e7:SAT"), ("azel_short", "180,90")]:
    put("fuzz_options", "seed_" + name, text)
