#!/usr/bin/env python3
"""Writes the named broken inputs of tests/data/broken/{toml,dem,footprints,terrain,ephemeris,slices}/ and cases.txt
(the list tests/tools/test_broken_inputs.cpp runs through build/tools/umbra). Run from anywhere; the files are
committed, so this is only needed to change the set. Every input is small and made here by hand (CC0); the TLE and
RINEX records are copied from tests/data/shared/gnss-2012 (IGS/CDDIS, public) and tests/data/geo."""
import os, random, shutil

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", "..", ".."))
cases = []  # (name, status, expected substrings, umbra arguments)


def write(rel, data, mode="w"):
    p = os.path.join(HERE, rel)
    os.makedirs(os.path.dirname(p), exist_ok=True)
    with open(p, mode) as f:
        f.write(data)
    return rel


def case(name, status, expect, args):
    assert "|" not in expect and "|" not in args, name
    cases.append((name, status, expect, args))


# ---------------------------------------------------------------- scenario TOML (umbra scene FILE --out OUT)
BASE = """version = 1

[terrain]
dem = "../dem_ok.asc"

[source]
kind = "transmitter"
position = [320040, 130040]
height_above_ground_m = 10
frequency_hz = 2.4e9

[receivers]
grid_spacing_m = 8
"""


def scenario(name, text, status, expect, extra=""):
    rel = write("toml/%s.toml" % name, text)
    case("toml_" + name, status, expect, "scene @B@/%s --out @OUT@ --quiet%s" % (rel, extra))


def with_base(name, insert_after, addition, status, expect, extra=""):
    """BASE with `addition` inserted after the line `insert_after` (or appended when None)."""
    t = BASE
    if insert_after is None:
        t = t + addition
    else:
        assert insert_after in t, insert_after
        t = t.replace(insert_after, insert_after + addition, 1)
    scenario(name, t, status, expect, extra)


def replace_base(name, old, new, status, expect, extra=""):
    assert old in BASE, old
    scenario(name, BASE.replace(old, new, 1), status, expect, extra)


scenario("empty", "", 2, "empty.toml && missing required key 'version'")
write("toml/binary_garbage.toml", bytes(random.Random(1).randrange(256) for _ in range(600)), "wb")
case("toml_binary_garbage", 2, "binary_garbage.toml:", "scene @B@/toml/binary_garbage.toml --out @OUT@ --quiet")
scenario("duplicate_key", BASE + "grid_spacing_m = 4\n", 2, "duplicate_key.toml:14 && grid_spacing_m")
scenario("duplicate_table", BASE + "\n[source]\nfrequency_hz = 1e9\n", 2, "duplicate_table.toml:15:1 && cannot redefine existing table 'source'")
replace_base("version_2", "version = 1", "version = 2", 2, "version_2.toml:1 && version = 2")
replace_base("version_string", "version = 1", 'version = "1"', 2, "version_string.toml:1 && version && wrong type")
with_base("unknown_top_key", None, "\n[sauce]\nkind = 1\n", 2, "unknown_top_key.toml:15:2 && unknown key 'sauce' && did you mean 'source'?")
replace_base("misspelled_key", "frequency_hz = 2.4e9", "frequncy_hz = 2.4e9", 2,
             "misspelled_key.toml:10 && frequncy_hz && frequency_hz")
replace_base("frequency_zero", "frequency_hz = 2.4e9", "frequency_hz = 0", 2,
             "frequency_zero.toml:10:1 && source.frequency_hz = 0 is not in [1000000, 1000000000000]")
replace_base("frequency_nan", "frequency_hz = 2.4e9", "frequency_hz = nan", 2,
             "frequency_nan.toml:10 && source.frequency_hz = nan")
replace_base("frequency_inf", "frequency_hz = 2.4e9", "frequency_hz = inf", 2,
             "frequency_inf.toml:10 && source.frequency_hz = inf")
replace_base("frequency_unit_string", "frequency_hz = 2.4e9", 'frequency_hz = "2.4 GHz"', 2,
             "frequency_unit_string.toml:10 && source.frequency_hz && wrong type")
replace_base("frequency_in_ghz", "frequency_hz = 2.4e9", "frequency_hz = 2.4", 2,
             "frequency_in_ghz.toml:10:1 && source.frequency_hz = 2.4 is not in [1000000, 1000000000000]")
replace_base("receiver_height_negative", "grid_spacing_m = 8", "grid_spacing_m = 8\nheight_m = -1.5", 2,
             "receiver_height_negative.toml:14 && receivers.height_m = -1.5")
replace_base("grid_spacing_zero", "grid_spacing_m = 8", "grid_spacing_m = 0", 2,
             "grid_spacing_zero.toml:13 && receivers.grid_spacing_m = 0")
replace_base("grid_spacing_tiny", "grid_spacing_m = 8", "grid_spacing_m = 1e-4", 2,
             "grid_spacing_tiny.toml:13 && receivers.grid_spacing_m = 0.0001 && receivers && limit")
replace_base("grid_extent_huge", "grid_spacing_m = 8", "grid_spacing_m = 1\nextent = [-1e8, -1e8, 1e8, 1e8]", 2,
             "grid_extent_huge.toml:13 && receivers.extent && 50000000 receivers")
replace_base("grid_memory_budget", "grid_spacing_m = 8", "grid_spacing_m = 0.1", 2,
             "grid_memory_budget.toml:13 && a receiver grid of 800 x 800 receivers && the limit is 1 MiB (--max-memory",
             " --max-memory 1M")
scenario("max_memory_bad_unit", BASE, 2, "--max-memory: '12X' is not a memory size && 8G", " --max-memory 12X")
scenario("max_memory_zero", BASE, 2, "--max-memory: '0' is below one byte", " --max-memory 0")
replace_base("dem_missing", 'dem = "../dem_ok.asc"', 'dem = "../no_such_dem.asc"', 2,
             "dem_missing.toml:4 && no_such_dem.asc")
replace_base("dem_dev_zero", 'dem = "../dem_ok.asc"', 'dem = "/dev/zero"', 2,
             "/dev/zero: is a character device; a regular file is expected as the elevation raster")
replace_base("dem_is_directory", 'dem = "../dem_ok.asc"', 'dem = ".."', 2, "cannot open as an elevation raster")
case("toml_scenario_is_directory", 2, "toml && directory", "scene @B@/toml --out @OUT@ --quiet")
case("toml_scenario_dev_zero", 2, "/dev/zero && character device", "scene /dev/zero --out @OUT@ --quiet")
case("toml_scenario_fifo", 2, "FIFO", "run @FIFO@ --out @OUT@ --quiet")
scenario("deep_dotted_key", "version = 1\n" + ".".join("a" * 1 for _ in range(5000)) + " = 1\n", 2,
         "deep_dotted_key.toml:2 && nest")
scenario("long_unknown_key", "version = 1\n" + "k" * 200000 + " = 1\n", 2, "long_unknown_key.toml:2 && unknown key")
replace_base("name_traversal", "version = 1", 'version = 1\nname = "../../escape"', 2,
             "name_traversal.toml:2 && name && ../../escape")
replace_base("name_absolute", "version = 1", 'version = 1\nname = "/tmp/escape"', 2,
             "name_absolute.toml:2 && name && /tmp/escape")
replace_base("transmitter_1e12", "position = [320040, 130040]", "position = [1e12, 130040]", 2,
             "transmitter_1e12.toml:8 && source.position[0] = 1000000000000 is not in [-100000000, 100000000]")
replace_base("transmitter_nan", "position = [320040, 130040]", "position = [nan, 130040]", 2,
             "transmitter_nan.toml:8 && source.position && nan")
replace_base("transmitter_outside_terrain", "position = [320040, 130040]", "position = [0, 0]", 2,
             "transmitter_outside_terrain.toml && source.position (0, 0) is outside the terrain")
replace_base("transmitter_swapped_xy", "position = [320040, 130040]", "position = [130040, 320040]", 2,
             "transmitter_swapped_xy.toml && source.position (130040, 320040) is outside the terrain")
replace_base("transmitter_no_position", "position = [320040, 130040]\n", "", 2,
             "transmitter_no_position.toml && missing required key 'source.position'")
replace_base("transmitter_one_coordinate", "position = [320040, 130040]", "position = [320040]", 2,
             "transmitter_one_coordinate.toml:8 && source.position && 2 numbers")
replace_base("transmitter_with_azimuth", "frequency_hz = 2.4e9", "frequency_hz = 2.4e9\nazimuth_deg = 10", 2,
             "transmitter_with_azimuth.toml:11 && azimuth_deg")
replace_base("satellite_elevation_negative", 'kind = "transmitter"\nposition = [320040, 130040]\nheight_above_ground_m = 10\n',
             'kind = "satellite"\nelevation_deg = -5\n', 2, "satellite_elevation_negative.toml:8 && source.elevation_deg = -5")
replace_base("satellite_azimuth_360", 'kind = "transmitter"\nposition = [320040, 130040]\nheight_above_ground_m = 10\n',
             'kind = "satellite"\nazimuth_deg = 360\n', 2, "satellite_azimuth_360.toml:8 && source.azimuth_deg = 360")
replace_base("source_kind_unknown", 'kind = "transmitter"', 'kind = "laser"', 2,
             "source_kind_unknown.toml:7 && laser && transmitter")
WALL = '\n[[objects]]\nkind = "wall"\ncorners = [[320010, 130010, 10], [320030, 130010, 10], [320030, 130010, 20], [320010, 130010, %s]]\n'
with_base("object_corner_1e30", None, WALL % "1e30", 2,
          "object_corner_1e30.toml:17 && objects[0].corners[3][2] = 1e+30 is not in [-1e7, 1e7] m")
with_base("object_corner_nan", None, WALL % "nan", 2, "object_corner_nan.toml:17 && objects[0].corners[3][2] = nan")
with_base("object_corner_inf", None, WALL % "-inf", 2, "object_corner_inf.toml:17 && objects[0].corners[3][2] = -inf")
with_base("object_box_inverted", None, '\n[[objects]]\nkind = "box"\nmin = [320020, 130020, 20]\nmax = [320010, 130030, 30]\n',
          2, "object_box_inverted.toml:18 && max must exceed min")
with_base("object_box_1e12", None, '\n[[objects]]\nkind = "box"\nmin = [1e12, 130020, 20]\nmax = [2e12, 130030, 30]\n',
          2, "object_box_1e12.toml:17 && objects[0].min[0] = 1000000000000 is not in [-10000000, 10000000]")
with_base("object_far_from_origin", None,
          '\n[[objects]]\nkind = "box"\nmin = [-9.9e6, 130020, 0]\nmax = [-9.8e6, 130030, 30]\n', 2,
          "object_far_from_origin.toml && objects[0] has a vertex at (-9900000 && more than 1e7 m from the scene origin")
with_base("object_kind_unknown", None, '\n[[objects]]\nkind = "sphere"\n', 2,
          "object_kind_unknown.toml:16 && sphere && box")
with_base("material_unknown", None, '\n[materials]\nwalls = "cheese"\n', 2, "material_unknown.toml:16 && cheese")
replace_base("polarization_unknown", "frequency_hz = 2.4e9", 'frequency_hz = 2.4e9\npolarization = "diagonal"', 2,
             "polarization_unknown.toml:11 && diagonal && vertical")
with_base("point_duplicate_name", None,
          '\n[[receivers.point]]\nname = "a"\nx = 320040\ny = 130040\n\n[[receivers.point]]\nname = "a"\nx = 320050\ny = 130050\n',
          2, "point_duplicate_name.toml && \"a\"")
with_base("point_missing_x", None, '\n[[receivers.point]]\nname = "a"\ny = 130040\n', 2,
          "point_missing_x.toml:15 && missing required key 'receivers.point[0].x'")
with_base("point_x_text", None, '\n[[receivers.point]]\nx = "320040 m"\ny = 130040\n', 2,
          "point_x_text.toml:16 && receivers.point[0].x = \"320040 m\" has the wrong type: expected a number")
with_base("trace_order_7", None, "\n[trace]\nmax_reflection_order = 7\n", 2,
          "trace_order_7.toml:16 && trace.max_reflection_order = 7 && [1, 6]")
with_base("trace_threads_negative", None, "\n[trace]\nthreads = -2\n", 2,
          "trace_threads_negative.toml:16 && trace.threads = -2")
with_base("trace_order_float", None, "\n[trace]\nmax_reflection_order = 1.5\n", 2,
          "trace_order_float.toml:16 && trace.max_reflection_order")
CONST = ('\n[constellation]\nephemeris = "../ephemeris/good.tle"\n%s')
SAT = ('kind = "transmitter"\nposition = [320040, 130040]\nheight_above_ground_m = 10\n', '')
replace_base("constellation_missing_start", *SAT, 2, "constellation_missing_start.toml && constellation.start")
# (the replace above only removes the transmitter keys; the constellation table is appended below)
cases.pop()
os.remove(os.path.join(HERE, "toml/constellation_missing_start.toml"))
SKY = BASE.replace(*SAT)


def constellation(name, body, status, expect):
    scenario(name, SKY + CONST % body, status, expect)


constellation("constellation_missing_start", 'end = "2012-10-31T01:00:00Z"\n', 2,
              "constellation_missing_start.toml && constellation.start")
constellation("constellation_end_before_start", 'start = "2012-10-31T01:00:00Z"\nend = "2012-10-31T00:00:00Z"\n', 2,
              "constellation_end_before_start.toml:15:1 && constellation.end = \"2012-10-31T00:00:00Z\" is not after constellation.start")
constellation("constellation_bad_date", 'start = "2012-13-45T00:00:00Z"\nend = "2012-10-31T01:00:00Z"\n', 2,
              "constellation_bad_date.toml:14:1 && 2012-13-45 && month = 13 is not in [1, 12]")
constellation("constellation_step_zero",
              'start = "2012-10-31T00:00:00Z"\nend = "2012-10-31T01:00:00Z"\nstep_s = 0\n', 2,
              "constellation_step_zero.toml:16:1 && constellation.step_s = 0 is not in [1, 86400]")
scenario("constellation_ephemeris_missing",
         SKY + '\n[constellation]\nephemeris = "nope.tle"\nstart = "2012-10-31T00:00:00Z"\nend = "2012-10-31T01:00:00Z"\n',
         2, "constellation_ephemeris_missing.toml:13 && nope.tle")
replace_base("footprints_missing", "[receivers]", '[buildings]\nfootprints = "gone.geojson"\n\n[receivers]', 2,
             "footprints_missing.toml:13 && gone.geojson")
scenario("flat_without_extent", 'version = 1\n\n[terrain]\nkind = "flat"\n', 2,
         "flat_without_extent.toml && terrain.extent")
scenario("flat_extent_inverted", 'version = 1\n\n[terrain]\nkind = "flat"\nextent = [100, 0, 0, 100]\n', 2,
         "flat_extent_inverted.toml:5 && terrain.extent")
replace_base("on_bad_building_unknown", "[receivers]", '[buildings]\non_bad_building = "ignore"\n\n[receivers]', 2,
             "on_bad_building_unknown.toml:13 && ignore && skip")
scenario("integer_overflow", "version = 99999999999999999999\n", 2, "integer_overflow.toml:1")
scenario("unterminated_string", 'version = 1\nname = "open\n', 2, "unterminated_string.toml:2")
write("toml/utf16.toml", BASE.encode("utf-16"), "wb")
case("toml_utf16", 2, "utf16.toml:1", "scene @B@/toml/utf16.toml --out @OUT@ --quiet")
write("toml/nul_bytes.toml", (BASE[:40] + "\0\0\0" + BASE[40:]).encode(), "wb")
case("toml_nul_bytes", 2, "nul_bytes.toml:", "scene @B@/toml/nul_bytes.toml --out @OUT@ --quiet")

# ---------------------------------------------------------------- DEMs (each through a scenario naming it)
HDR = "ncols {c}\nnrows {r}\nxllcorner {x}\nyllcorner {y}\ncellsize {s}\nNODATA_value -9999\n"
with open(os.path.join(HERE, "dem_ok.prj")) as f:
    BNG = f.read()


def dem(name, text, status, expect, extra="", prj=True):
    write("dem/%s.asc" % name, text)
    if prj:
        write("dem/%s.prj" % name, BNG)
    scenario_text = BASE.replace('dem = "../dem_ok.asc"', 'dem = "../dem/%s.asc"' % name)
    write("dem/%s.toml" % name, scenario_text.replace("../dem/", ""))
    case("dem_" + name, status, expect, "scene @B@/dem/%s.toml --out @OUT@ --quiet%s" % (name, extra))


def grid(c, r, value=lambda i, j: 10 + 0.05 * i + 0.02 * j):
    def text(v):
        return "%.3f" % v if abs(v) < 1e12 else "%g" % v
    return "".join(" ".join(text(value(i, j)) for i in range(c)) + "\n" for j in range(r))


H40 = HDR.format(c=40, r=40, x=320000.0, y=130000.0, s=2.0)
dem("truncated_rows", H40 + grid(40, 10), 2, "truncated_rows.asc")
dem("header_huge", HDR.format(c=1000000, r=1000000, x=320000.0, y=130000.0, s=0.001) + grid(3, 3), 2,
    "header_huge.asc: raster of 1000000 x 1000000 nodes && would need 8382 GiB, the limit is")
dem("header_negative", HDR.format(c=-40, r=40, x=320000.0, y=130000.0, s=2.0) + grid(3, 3), 2, "header_negative.asc")
dem("heights_1e30", H40 + grid(40, 40, lambda i, j: 1e30 if (i, j) == (5, 7) else 10.0), 2,
    "heights_1e30.asc: cell (col 5, row 7) has height 1e+30 m; heights in [-100000, 100000] m are expected")
dem("heights_1e300", H40 + grid(40, 40, lambda i, j: 1e300 if (i, j) == (0, 0) else 10.0), 2,
    "heights_1e300.asc: cell (col 0, row 0) has height 3.40282e+38 m")  # GDAL reads ESRI ASCII as float32
dem("heights_feet_negative_huge", H40 + grid(40, 40, lambda i, j: -200000.0 if i == 39 else 10.0), 2,
    "heights_feet_negative_huge.asc: cell (col 39, row 0) has height -200000 m")
dem("cellsize_zero", HDR.format(c=40, r=40, x=320000.0, y=130000.0, s=0) + grid(40, 40), 2, "cellsize_zero.asc")
dem("cellsize_tiny", HDR.format(c=40, r=40, x=320000.0, y=130000.0, s=1e-9) + grid(40, 40), 2,
    "cellsize_tiny.asc: cell size 1e-09 x 1e-09 m is not in [0.001, 100000] m")
dem("extent_too_wide", HDR.format(c=40, r=40, x=320000.0, y=130000.0, s=1e5) + grid(40, 40), 2,
    "extent_too_wide.asc: grid extent 3900000 x 3900000 m && exceeds 1000000 m per axis")
dem("origin_huge", HDR.format(c=40, r=40, x=1e12, y=130000.0, s=2.0) + grid(40, 40), 2,
    "origin_huge.asc: grid origin (1e+12, 130080) is not within +-100000000 m")
dem("empty", "", 2, "empty.asc && cannot open as an elevation raster")
dem("one_node", HDR.format(c=1, r=1, x=320000.0, y=130000.0, s=2.0) + "10\n", 2,
    "one_node.asc: raster is 1x1 nodes; at least 2x2 are needed")
dem("all_nodata", H40 + grid(40, 40, lambda i, j: -9999), 2,
    "all_nodata.asc: every node is NoData; the grid has no terrain")
dem("memory_budget", H40 + grid(40, 40), 2,
    "memory_budget.asc: raster of 40 x 40 nodes && would need 14400 bytes, the limit is 10240 bytes", " --max-memory 10K")
# GDAL's AAIGrid driver reads an unparsable cell as 0: umbra checks every token (geo/src/raster.cpp).
dem("text_cell", H40 + grid(40, 40).replace("10.100 10.150", "10.100 abc", 1), 2,
    'text_cell.asc: line 7: cell (col 3, row 0) is "abc"; a number (or the NODATA_value) is expected')
dem("decimal_comma", H40 + grid(40, 40).replace("10.420 10.470", "10.420 10,470", 1), 2,
    'decimal_comma.asc: line 8: cell (col 9, row 1) is "10,470"; a number (or the NODATA_value) is expected')
dem("extra_cells", H40 + grid(40, 40) + "10.0 11.0\n", 2,
    "extra_cells.asc: holds 1602 cell values; the header's ncols x nrows = 40 x 40 = 1600 are expected")
tif = open(os.path.join(ROOT, "tests/data/taunton_small/dtm.tif"), "rb").read()
write("dem/truncated.tif", tif[:3000], "wb")
write("dem/truncated_tif.toml", BASE.replace('dem = "../dem_ok.asc"', 'dem = "truncated.tif"'))
case("dem_truncated_geotiff", 2, "truncated.tif", "scene @B@/dem/truncated_tif.toml --out @OUT@ --quiet")
write("dem/garbage.tif", bytes(random.Random(2).randrange(256) for _ in range(4000)), "wb")
write("dem/garbage_tif.toml", BASE.replace('dem = "../dem_ok.asc"', 'dem = "garbage.tif"'))
case("dem_garbage_geotiff", 2, "garbage.tif && cannot open as an elevation raster",
     "scene @B@/dem/garbage_tif.toml --out @OUT@ --quiet")
write("dem/text_as_tif.tif", "this is not a GeoTIFF\n")
write("dem/text_as_tif.toml", BASE.replace('dem = "../dem_ok.asc"', 'dem = "text_as_tif.tif"'))
case("dem_text_as_geotiff", 2, "text_as_tif.tif && cannot open as an elevation raster",
     "scene @B@/dem/text_as_tif.toml --out @OUT@ --quiet")

# ---------------------------------------------------------------- footprints (on_bad_building = "fail")


def footprints(name, file_name, status, expect, data=None, mode="w"):
    if data is not None:
        write("footprints/" + file_name, data, mode)
    text = BASE.replace('dem = "../dem_ok.asc"', 'dem = "../dem_ok.asc"').replace(
        "[receivers]", '[buildings]\nfootprints = "%s"\nid_attribute = "id"\non_bad_building = "fail"\n\n[receivers]' %
        (file_name if data is not None else "../" + file_name))
    write("footprints/%s.toml" % name, text)
    case("fp_" + name, status, expect, "scene @B@/footprints/%s.toml --out @OUT@ --quiet" % name)


footprints("bowtie", "bowtie.geojson", 2, "bowtie.geojson && building bowtie: self-intersecting outer ring near (")
footprints("zero_area", "zero_area.geojson", 2, "zero_area.geojson && building flat: outer ring has zero area near (")
footprints("hole_outside", "hole_outside_shell.geojson", 2, "hole_outside_shell.geojson && building hole: hole 1 outside its shell")
footprints("negative_height", "negative_height.geojson", 2,
           "negative_height.geojson && building neg: attribute 'height' = -5 m; a height > 0 is expected")
footprints("too_tall", "geo_too_tall.geojson", 2, "geo_too_tall.geojson && building tall: height 1e+30 m")
footprints("mixed_crs", "mixed_crs.geojson", 2, "mixed_crs.geojson && building lonlat: outline is outside the terrain")
footprints("bad_heights", "bad_heights.geojson", 2, "bad_heights.geojson && building lev_text && three")
footprints("no_prj_shapefile", "no_prj.shp", 2, "no_prj && has no CRS (missing .prj?)")


def fc(features, crs=None):
    head = '{"type": "FeatureCollection", '
    if crs:
        head += '"crs": {"type": "name", "properties": {"name": "%s"}}, ' % crs
    return head + '"features": [' + ", ".join(features) + "]}\n"


def poly(fid, coords, height=8.0, kind="Polygon"):
    ring = ", ".join("[%r, %r]" % p for p in coords)
    geom = '{"type": "%s", "coordinates": [[%s]]}' % (kind, ring)
    if kind == "LineString":
        geom = '{"type": "LineString", "coordinates": [%s]}' % ring
    return '{"type": "Feature", "properties": {"id": "%s", "height": %s}, "geometry": %s}' % (fid, height, geom)


BNG_CRS = "urn:ogc:def:crs:EPSG::27700"
SQ = [(320050.3, 130021.1), (320060.7, 130021.1), (320060.7, 130029.7), (320050.3, 130029.7), (320050.3, 130021.1)]
footprints("empty_file", "empty.geojson", 2, "empty.geojson", "")
footprints("garbage", "garbage.geojson", 2, "garbage.geojson",
           bytes(random.Random(3).randrange(256) for _ in range(900)), "wb")
good = fc([poly("ok", SQ), poly("b", [(p[0] + 20, p[1] + 20) for p in SQ])], BNG_CRS)
footprints("truncated", "truncated.geojson", 2, "truncated.geojson", good[: len(good) // 2])
footprints("swapped_lat_lon", "swapped_lat_lon.geojson", 2,
           "swapped_lat_lon.geojson && building ll: outline is outside the terrain",
           fc([poly("ll", [(50.95, -3.10), (50.95, -3.0999), (50.9501, -3.0999), (50.9501, -3.10), (50.95, -3.10)])],
              "urn:ogc:def:crs:OGC:1.3:CRS84"))
footprints("coordinate_1e30", "coordinate_1e30.geojson", 2, "coordinate_1e30.geojson && building far",
           fc([poly("far", [(1e30, 130021.1)] + SQ[1:4] + [(1e30, 130021.1)])], BNG_CRS))
footprints("utm_crs_mismatch", "utm_crs_mismatch.geojson", 2,
           "utm_crs_mismatch.geojson && building utm: outline is outside the terrain",
           fc([poly("utm", SQ)], "urn:ogc:def:crs:EPSG::32630"))
footprints("height_nan_text", "height_nan_text.geojson", 2, "height_nan_text.geojson && building nan && NaN",
           fc([poly("nan", SQ, '"NaN"')], BNG_CRS))
footprints("height_1e30_levels", "levels.geojson", 2, "levels.geojson && building lv",
           '{"type": "FeatureCollection", "crs": {"type": "name", "properties": {"name": "%s"}}, "features": [{"type": "Feature", "properties": {"id": "lv", "building:levels": 1e30}, "geometry": {"type": "Polygon", "coordinates": [[%s]]}}]}\n'
           % (BNG_CRS, ", ".join("[%r, %r]" % p for p in SQ)))
footprints("two_vertices", "two_vertices.geojson", 2, "two_vertices.geojson && building two",
           fc([poly("two", [SQ[0], SQ[1], SQ[0]])], BNG_CRS))
footprints("spike", "spike.geojson", 2, "spike.geojson && building spike",
           fc([poly("spike", [SQ[0], SQ[1], (320070.0, 130025.0), SQ[1], SQ[2], SQ[3], SQ[0]])], BNG_CRS))
footprints("outside_terrain", "outside.geojson", 2, "outside.geojson && building away: outline is outside the terrain",
           fc([poly("away", [(p[0] + 5000, p[1]) for p in SQ])], BNG_CRS))
os.makedirs(os.path.join(HERE, "footprints"), exist_ok=True)
shutil.copyfile(os.path.join(HERE, "no_prj.shp"), os.path.join(HERE, "footprints/no_shx.shp"))
shutil.copyfile(os.path.join(HERE, "no_prj.dbf"), os.path.join(HERE, "footprints/no_shx.dbf"))
write("footprints/no_shx.prj", BNG)
footprints("shapefile_without_shx", "no_shx.shp", 2, "no_shx.shp")
shp = open(os.path.join(HERE, "no_prj.shp"), "rb").read()
write("footprints/truncated_shp.shp", shp[: len(shp) // 2], "wb")
shutil.copyfile(os.path.join(HERE, "no_prj.shx"), os.path.join(HERE, "footprints/truncated_shp.shx"))
shutil.copyfile(os.path.join(HERE, "no_prj.dbf"), os.path.join(HERE, "footprints/truncated_shp.dbf"))
write("footprints/truncated_shp.prj", BNG)
footprints("shapefile_truncated", "truncated_shp.shp", 2, "truncated_shp")

# ---------------------------------------------------------------- contour terrain lines (terrain.contours)


def terrain_lines(name, data, status, expect, attr=None):
    write("terrain/%s.geojson" % name, data)
    extra = '\nelevation_attribute = "%s"' % attr if attr else ""
    t = BASE.replace('dem = "../dem_ok.asc"', 'contours = "%s.geojson"%s\ncell_m = 5' % (name, extra))
    t = t.replace("position = [320040, 130040]", "position = [50, 50]")
    write("terrain/%s.toml" % name, t)
    case("terrain_" + name, status, expect, "scene @B@/terrain/%s.toml --out @OUT@ --quiet" % name)


def line(elev, coords, key="elev"):
    return '{"type": "Feature", "properties": {"%s": %s}, "geometry": {"type": "LineString", "coordinates": [%s]}}' % (
        key, elev, ", ".join("[%r, %r]" % p for p in coords))


terrain_lines("no_lines", fc([]), 2, "no_lines.geojson")
terrain_lines("elev_missing", fc([line(5, [(0, 50), (100, 50)], key="height")]), 2, "elev_missing.geojson && elev")
terrain_lines("elev_text", fc([line('"high"', [(0, 50), (100, 50)])]), 2, "elev_text.geojson && high")
terrain_lines("elev_nan", fc([line('"NaN"', [(0, 50), (100, 50)])]), 2, "elev_nan.geojson && NaN")
terrain_lines("garbage", "\x00\x01garbage{{{", 2, "garbage.geojson")
terrain_lines("wrong_attribute", fc([line(5, [(0, 50), (100, 50)])]), 2, "wrong_attribute.geojson && altitude",
              attr="altitude")
terrain_lines("crossing_lines", fc([line(5, [(0, 20), (100, 80)]), line(10, [(0, 80), (100, 20)])]), 2,
              "crossing_lines.geojson")

# ---------------------------------------------------------------- ephemerides (umbra sky)
SKYARGS = "--site 51.063,-3.116,60 --start 2012-10-31T00:00:00Z --end 2012-10-31T01:00:00Z --step 900 --quiet"
with open(os.path.join(ROOT, "tests/data/shared/gnss-2012/TLE_GNSS_20121101.txt")) as f:
    tle_lines = [l.rstrip("\n") for l in f if not l.startswith("#")]
TLE = "\n".join(tle_lines[:3]) + "\n"
write("ephemeris/good.tle", TLE)


def eph(name, option, file_name, data, status, expect, mode="w", args=SKYARGS):
    if data is not None:
        write("ephemeris/" + file_name, data, mode)
        path = "@B@/ephemeris/" + file_name
    else:
        path = file_name
    case(name, status, expect, "sky %s %s %s" % (option, path, args))


eph("tle_empty", "--tle", "empty.tle", "", 2, "empty.tle")
eph("tle_only_line_1", "--tle", "line1.tle", tle_lines[0] + "\n" + tle_lines[1] + "\n", 2, "line1.tle:")
l1 = tle_lines[1]
eph("tle_bad_checksum", "--tle", "checksum.tle",
    tle_lines[0] + "\n" + l1[:-1] + str((int(l1[-1]) + 1) % 10) + "\n" + tle_lines[2] + "\n", 2, "checksum.tle:2 && checksum")
eph("tle_garbage", "--tle", "garbage.tle", bytes(random.Random(4).randrange(256) for _ in range(500)), 2, "garbage.tle",
    "wb")
eph("tle_dev_zero", "--tle", "/dev/zero", None, 2, "/dev/zero: is a character device; a regular file is expected as the TLE file")
eph("tle_fifo", "--tle", "@FIFO@", None, 2, "FIFO (named pipe); a regular file is expected as the TLE file")
eph("tle_directory", "--tle", "@B@/ephemeris", None, 2, "ephemeris: is a directory")
eph("tle_swapped_lines", "--tle", "swapped.tle", tle_lines[0] + "\n" + tle_lines[2] + "\n" + tle_lines[1] + "\n", 2,
    "swapped.tle:2")
eph("tle_letters_in_number", "--tle", "letters.tle",
    tle_lines[0] + "\n" + tle_lines[1] + "\n" + tle_lines[2][:8] + "5X.4624" + tle_lines[2][15:] + "\n", 2, "letters.tle:3")
eph("tle_wrong_sky_date", "--tle", "@B@/ephemeris/good.tle", None, 2, "2012-10-31T25:00:00Z && hour = 25 is not in [0, 23]",
    args=SKYARGS.replace("2012-10-31T00:00:00Z", "2012-10-31T25:00:00Z"))
# the shared TLE path with a swapped site (longitude, latitude): latitude -3.116 is valid, so the error is the site
eph("sky_site_out_of_range", "--tle", "@B@/ephemeris/good.tle", None, 2, "--site && 91",
    args=SKYARGS.replace("51.063,-3.116,60", "91,-3.116,60"))
with open(os.path.join(ROOT, "tests/data/shared/gnss-2012/brdc3050.12n")) as f:
    rinex2 = f.read().split("\n")
RINEX2 = "\n".join(rinex2[:16]) + "\n"
eph("rinex2_truncated_record", "--rinex", "truncated.12n", "\n".join(rinex2[:12]) + "\n", 2, "truncated.12n")
eph("rinex2_bad_number", "--rinex", "bad_number.12n",
    RINEX2.replace("0.515370994186D+04", "0.51537099X186D+04"), 2, "bad_number.12n:11 && sqrt(A)")
eph("rinex2_no_end_of_header", "--rinex", "no_header_end.12n",
    "\n".join(l for l in rinex2[:16] if "END OF HEADER" not in l) + "\n", 2, "no_header_end.12n && END OF HEADER")
eph("rinex2_bad_version", "--rinex", "bad_version.12n", RINEX2.replace("     2    ", "     9    ", 1), 2,
    "bad_version.12n:1 && version")
eph("rinex2_empty", "--rinex", "empty.12n", "", 2, "empty.12n")
eph("rinex2_observation_file", "--rinex", "obs.12o", RINEX2.replace("N: GPS NAV DATA", "O: OBSERVATION  ").replace(
    "NAVIGATION DATA", "OBSERVATION DATA"), 2, "obs.12o:1")
with open(os.path.join(ROOT, "tests/data/geo/brdm3050_gps_sample.12p")) as f:
    rinex3 = f.read().split("\n")
RINEX3 = "\n".join(rinex3[:17]) + "\n"
eph("rinex3_bad_version", "--rinex", "v399.12p", RINEX3.replace("3.04", "3.99", 1), 2, "v399.12p:1 && 3.99")
eph("rinex3_truncated", "--rinex", "truncated.12p", "\n".join(rinex3[:12]) + "\n", 2, "truncated.12p")
eph("rinex3_bad_epoch", "--rinex", "bad_epoch.12p", RINEX3.replace("G01 2012 10 31 00 00 00", "G01 2012 13 31 00 00 00"),
    2, "bad_epoch.12p:10")


def sp3(n_epochs=12, declared=None, swap=False, bad=None, sats=1):
    declared = n_epochs if declared is None else declared
    out = ["#cP2012 10 31  0  0  0.00000000 %7d ORBIT IGS08 HLM  IGS" % declared,
           "## 1712 259200.00000000   900.00000000 56231 0.0000000000000",
           "+  %3d   " % sats + "".join("G%02d" % (k + 1) for k in range(sats)),
           "++         2",
           "%c G  cc GPS ccc cccc cccc cccc cccc ccccc ccccc ccccc ccccc",
           "/* broken-input sample (umbra, CC0)"]
    import math
    order = list(range(n_epochs))
    if swap:
        order[3], order[4] = order[4], order[3]
    for e in order:
        m, s = divmod(e * 900, 3600)
        out.append("*  2012 10 31 %2d %2d  0.00000000" % (m, s // 60))
        for k in range(sats):
            a = 2 * math.pi * (e * 900 / 43082.0) + k
            out.append("PG%02d%14.6f%14.6f%14.6f    123.456789" % (k + 1, 26560 * math.cos(a), 26560 * math.sin(a), 100.0))
    out.append("EOF")
    text = "\n".join(out) + "\n"
    if bad:
        text = text.replace(*bad)
    return text


write("ephemeris/good.sp3", sp3())
eph("sp3_truncated", "--sp3", "truncated.sp3", sp3(declared=12, n_epochs=7), 2,
    "truncated.sp3:1 && header declares 12 epochs but the file has 7")
eph("sp3_bad_number", "--sp3", "bad_number.sp3", sp3(bad=("PG01  26560.000000", "PG01  26X60.000000")), 2,
    "bad_number.sp3:8 && x [km]")
eph("sp3_epochs_out_of_order", "--sp3", "order.sp3", sp3(swap=True), 2, "order.sp3:15 && epoch does not increase")
eph("sp3_satellite_count", "--sp3", "count.sp3", sp3(bad=("+    1   G01", "+    2   G01")), 2,
    "count.sp3:3 && header declares 2 satellites but lists 1")
eph("sp3_version_a", "--sp3", "version_a.sp3", sp3(bad=("#cP", "#aP")), 2, "version_a.sp3:1 && SP3-a/b")
eph("sp3_position_1e9_km", "--sp3", "far.sp3", sp3(bad=("PG01  26560.000000", "PG01 9.9999999e+08")), 2,
    "far.sp3:8 && within 1e6 km")
eph("sp3_unknown_time_system", "--sp3", "time.sp3", sp3(bad=(" GPS ccc", " XYZ ccc")), 2, "time.sp3:5 && time system")
eph("sp3_empty", "--sp3", "empty.sp3", "", 2, "empty.sp3 && empty file")

# ---------------------------------------------------------------- slice contours (umbra reconstruct)


def contours(name, data, status, expect, mode="w", ext="txt", extra=""):
    write("slices/%s.%s" % (name, ext), data, mode)
    case("slices_" + name, status, expect, "reconstruct @B@/slices/%s.%s --out @OUT@/mesh.ply --quiet%s" % (name, ext, extra))


SQUARE = "0 0\n10 0\n10 10\n0 10\n"
GOOD = "umbra-contours 1\nstack s\nslice 0\ncontour a 4\n" + SQUARE + "slice 5\ncontour b 4\n" + SQUARE
contours("empty", "", 2, "empty.txt: empty contour file")
contours("garbage", bytes(random.Random(5).randrange(1, 256) for _ in range(400)), 2, "garbage.txt", "wb")
contours("header_version_2", GOOD.replace("umbra-contours 1", "umbra-contours 2"), 2,
         "header_version_2.txt:1 && expected 'umbra-contours 1'")
contours("count_huge", GOOD.replace("contour b 4", "contour b 1000000000000"), 2,
         "count_huge.txt:14 && contour 'b' ends after 4 of 1000000000000 vertices")
contours("count_negative", GOOD.replace("contour b 4", "contour b -4"), 2,
         "count_negative.txt:10 && contour vertex count = '-4' is not a non-negative integer")
contours("vertex_nan", GOOD.replace("10 10\n", "nan 10\n", 1), 2, "vertex_nan.txt:7 && x = 'nan' is not a finite number")
contours("vertex_text", GOOD.replace("10 10\n", "10 ten\n", 1), 2, "vertex_text.txt:7 && y = 'ten' is not a finite number")
contours("vertex_three_numbers", GOOD.replace("10 10\n", "10 10 3\n", 1), 2, "vertex_three_numbers.txt:7 && expected 'x y'")
contours("two_vertices", GOOD.replace("contour b 4\n" + SQUARE, "contour b 2\n0 0\n10 0\n"), 2,
         "two_vertices.txt:10 && contour 'b' has 2 distinct vertices; expected at least 3")
contours("contour_before_slice", "umbra-contours 1\ncontour a 4\n" + SQUARE, 2, "contour_before_slice.txt:2 && before any 'slice Z'")
contours("slice_z_text", GOOD.replace("slice 5", "slice five"), 2, "slice_z_text.txt:9 && slice z = 'five'")
contours("unknown_keyword", GOOD + "polygon c 3\n", 2, "unknown_keyword.txt:15 && unknown keyword 'polygon'")
contours("unrecognised_format", "hello\n" + SQUARE, 2, "unrecognised_format.txt:1 && unrecognised contour file")
contours("bowtie", GOOD.replace("contour b 4\n" + SQUARE, "contour b 4\n0 0\n10 10\n10 0\n0 10\n"), 2, "bowtie.txt && b")
GOODJ = '{"format": "umbra-contours", "version": 1, "stacks": [{"name": "s", "slices": [{"z": 0, "contours": [{"id": "a", "points": [[0, 0], [10, 0], [10, 10], [0, 10]]}]}, {"z": 5, "contours": [{"id": "b", "points": [[0, 0], [10, 0], [10, 10], [0, 10]]}]}]}]}\n'
contours("json_truncated", GOODJ[:120], 2, "json_truncated.json && invalid JSON", ext="json")
contours("json_missing_z", GOODJ.replace('"z": 5, ', ""), 2, "json_missing_z.json: stack 's' slice 1 && missing numeric 'z'",
         ext="json")
contours("json_points_not_array", GOODJ.replace('"points": [[0, 0], [10, 0], [10, 10], [0, 10]]}]}]}]}',
                                                '"points": "0 0 10 0 10 10"}]}]}]}'), 2,
         "json_points_not_array.json && 'points' must be an array", ext="json")
contours("json_version_2", GOODJ.replace('"version": 1', '"version": 2'), 2, "json_version_2.json && version = 2; expected 1",
         ext="json")
contours("json_point_text", GOODJ.replace("[10, 10]", '["10", 10]', 1), 2,
         "json_point_text.json && point 2 = [\"10\",10]; expected [x, y]", ext="json")
contours("json_no_format", '{"stacks": []}\n', 2, "json_no_format.json && \"format\": \"umbra-contours\"", ext="json")
DICOM = "ROI 1 prostate 2\nCONTOUR 4 CLOSED_PLANAR 0\n0 0 0\n10 0 0\n10 10 0\n0 10 0\nCONTOUR 4 CLOSED_PLANAR 5\n0 0 5\n10 0 5\n10 10 5\n0 10 5\n"
contours("dicom_off_plane", DICOM.replace("10 10 5", "10 10 7"), 2,
         "dicom_off_plane.txt:10 && point z = 7 is off the contour plane z = 5")
contours("dicom_more_contours", DICOM.replace("prostate 2", "prostate 1"), 2,
         "dicom_more_contours.txt:7 && more contours than announced")
contours("dicom_fewer_contours", DICOM.replace("prostate 2", "prostate 3") + "ROI 2 bladder 1\n", 2,
         "dicom_fewer_contours.txt:12 && announced 1 more contours")
contours("dicom_truncated", DICOM[:-12], 2, "dicom_truncated.txt:10 && expected 'x y z', got '10 '")
case("slices_dev_zero", 2, "/dev/zero: is a character device; a regular file is expected as the contour file",
     "reconstruct /dev/zero --out @OUT@/mesh.ply --quiet")
case("slices_fifo", 2, "FIFO (named pipe); a regular file is expected as the contour file",
     "reconstruct @FIFO@ --out @OUT@/mesh.ply --quiet")
case("slices_directory", 2, "slices: is a directory; a regular file is expected as the contour file",
     "reconstruct @B@/slices --out @OUT@/mesh.ply --quiet")
write("slices/good.txt", GOOD)
case("slices_memory_budget", 2, "good.txt: reading the contour file && would need && the limit is 100 bytes",
     "reconstruct @B@/slices/good.txt --out @OUT@/mesh.ply --quiet --max-memory 100")
case("slices_bad_output_extension", 2, "--out && expected a .ply, .obj or .glb",
     "reconstruct @B@/slices/good.txt --out @OUT@/mesh.stl --quiet")

# ---------------------------------------------------------------- session 7: parsers fuzzed since, issue 17's classes
# Templates (templates/NAME.in): the test writes them into @W@ with @FIFO@ and @B@ replaced (inputs that cannot be
# committed: a FIFO's path). @W@/unknown_key_10mb.toml is written by the test itself (10 MB).
def template(name, text):
    write("templates/%s.in" % name, text)


FLAT = """version = 1

[terrain]
kind = "flat"
extent = [-200, -200, 200, 200]

[source]
kind = "transmitter"
position = [0, 0]
height_above_ground_m = 10
frequency_hz = 2.4e9
"""
template("dem_fifo.toml", BASE.replace('dem = "../dem_ok.asc"', 'dem = "@FIFO@"'))
case("dem_fifo", 2, "FIFO (named pipe); a regular file is expected as the elevation raster", "scene @W@/dem_fifo.toml --out @OUT@ --quiet")
case("toml_unknown_key_10mb", 2, "unknown_key_10mb.toml && unknown key", "scene @W@/unknown_key_10mb.toml --out @OUT@ --quiet")
# An ephemeris of format "auto" is sniffed from its first line: /dev/zero has none and a FIFO never ends (neither
# may be read before the regular-file check).
template("ephemeris_fifo.toml", SKY.replace('dem = "../dem_ok.asc"', 'dem = "@B@/dem_ok.asc"') + '\n[constellation]\nephemeris = "@FIFO@"\nstart = "2012-10-31T00:00:00Z"\n'
         'end = "2012-10-31T01:00:00Z"\n')
case("toml_constellation_ephemeris_fifo", 2, "FIFO (named pipe); a regular file is expected",
     "run @W@/ephemeris_fifo.toml --out @OUT@ --quiet")
scenario("constellation_ephemeris_dev_zero",
         SKY + '\n[constellation]\nephemeris = "/dev/zero"\nstart = "2012-10-31T00:00:00Z"\nend = "2012-10-31T01:00:00Z"\n',
         2, "/dev/zero: is a character device; a regular file is expected")

def antenna(name, file_name, data, kind, status, expect, mode="w"):
    if data is not None:
        write("antenna/" + file_name, data, mode)
        path = file_name
    else:
        path = file_name
    write("antenna/%s.toml" % name, FLAT + '\n[source.antenna]\nkind = "%s"\nfile = "%s"\n\n[[receivers.point]]\nname = "a"\nx = 50\ny = 0\n'
          % (kind, path))
    case("antenna_" + name, status, expect, "scene @B@/antenna/%s.toml --out @OUT@ --quiet" % name)


CSV_HEAD = "theta_deg,phi_deg,e_theta_re,e_theta_im,e_phi_re,e_phi_im\n"
antenna("csv_dev_zero", "/dev/zero", None, "csv", 2, "/dev/zero: is not a regular file (a device?); a regular file is expected as the antenna pattern (CSV)")
antenna("msi_directory", ".", None, "msi", 2, "is a directory; a regular file is expected as the antenna pattern (MSI)")
antenna("csv_field_huge", "field_huge.csv", CSV_HEAD + "0,0,1e200,0,0,0\n0,180,1,0,0,0\n180,0,1,0,0,0\n180,180,1,0,0,0\n", "csv", 2,
        "field_huge.csv:2: e_theta_re = && is not in [-1e+100, 1e+100]")
antenna("csv_gain_huge", "gain_huge.csv", "theta_deg,phi_deg,gain_theta_dbi,phase_theta_deg,gain_phi_dbi,phase_phi_deg\n"
        "0,0,3,0,-inf,0\n0,180,3,0,-inf,0\n180,0,3,0,5000,0\n180,180,3,0,-inf,0\n", "csv", 2,
        "gain_huge.csv:4: gain_phi_dbi = 5000 is not in [-300, 300] dBi")
# 1001 theta values (one row each at phi 0) and 1000 phi values (at theta 0): a grid of 1,001,000 nodes from 2000
# rows, refused before the grid is allocated (two such axes of 1e5 values would ask for 320 GB).
antenna("csv_sparse_grid", "sparse.csv", CSV_HEAD + "".join("%.2f,0,1,0,0,0\n" % (t * 0.18) for t in range(1001)) +
        "".join("0,%.2f,1,0,0,0\n" % (p * 0.36) for p in range(1, 1000)), "csv", 2,
        "sparse.csv: the grid of 1001 theta and 1000 phi values needs 1001000 rows, the file has 2000")
antenna("csv_missing_node", "missing.csv", CSV_HEAD + "0,0,1,0,0,0\n0,180,1,0,0,0\n180,0,1,0,0,0\n", "csv", 2,
        "missing.csv: the grid misses (theta_deg, phi_deg) = (180, 180)")
antenna("msi_gain_huge", "gain_huge.msi", "NAME a\nGAIN 1e300 dBi\nHORIZONTAL 1\n0 0\nVERTICAL 1\n0 0\n", "msi", 2,
        "gain_huge.msi:2: GAIN \"1e300 dBi\" is not in [-300, 300] dBi")
antenna("msi_attenuation_huge", "att_huge.msi", "NAME a\nGAIN 10 dBi\nHORIZONTAL 2\n0 0\n180 -1e305\nVERTICAL 1\n0 0\n", "msi", 2,
        "att_huge.msi:5: HORIZONTAL attenuation -1e305 dB is not in [-1000, 1000]")
antenna("msi_frequency_inf", "freq_inf.msi", "NAME a\nFREQUENCY inf GHz\nGAIN 10 dBi\nHORIZONTAL 1\n0 0\nVERTICAL 1\n0 0\n", "msi", 2,
        "freq_inf.msi:2: FREQUENCY \"inf GHz\" is above 1e7 MHz")
template("antenna_fifo.toml", FLAT + '\n[source.antenna]\nkind = "msi"\nfile = "@FIFO@"\n\n[[receivers.point]]\nname = "a"\nx = 50\ny = 0\n')
case("antenna_msi_fifo", 2, "FIFO (named pipe); a regular file is expected as the antenna pattern (MSI)",
     "scene @W@/antenna_fifo.toml --out @OUT@ --quiet")


def trajectory(name, body, status, expect, data=None, file_name=None, crs=False):
    if data is not None:
        write("trajectory/" + file_name, data)
    # GPX needs a scene with a CRS: the BNG terrain of BASE (without its receiver grid).
    head = BASE.replace('dem = "../dem_ok.asc"', 'dem = "../dem_ok.asc"').replace("[receivers]\ngrid_spacing_m = 8\n", "") if crs else FLAT
    write("trajectory/%s.toml" % name, head + "\n[trajectory]\n" + body)
    case("trajectory_" + name, status, expect, "run @B@/trajectory/%s.toml --out @OUT@ --quiet" % name)


trajectory("csv_step_1e-307", 'file = "step.csv"\n', 2, "step.csv:3 && time 1e-307 s is not after the previous sample's 0 s && by at least 1 µs",
           "time,x,y\n0,0,0\n1e-307,100000000,0\n", "step.csv")
trajectory("polyline_too_short", "polyline = [[0, 0], [1e-3, 0]]\nspeed_m_s = 1e4\n", 2,
           "polyline_too_short.toml:14 && the polyline (0.001 m at 10000 m/s && gives samples less than 1 µs apart")
trajectory("polyline_step_tiny", "polyline = [[0, 0], [100, 0]]\nspeed_m_s = 10\nstep_s = 1e-12\n", 2,
           "polyline_step_tiny.toml:14 && a sample every 1e-12 s) gives samples less than 1 µs apart")
trajectory("gpx_no_time", 'file = "no_time.gpx"\n', 2, "no_time.gpx:2 && point has no <time>",
           '<gpx>\n<trk><trkseg><trkpt lat="51" lon="-3"></trkpt><trkpt lat="51.1" lon="-3"></trkpt></trkseg></trk></gpx>\n',
           "no_time.gpx", crs=True)

# OSM other_tags (GDAL's hstore field) and lengths with units, through the building reader (on_bad_building = "fail").
SQ2 = [(320020, 130060), (320030, 130060), (320030, 130050), (320020, 130050), (320020, 130060)]
footprints("other_tags_malformed", "other_tags.geojson", 2,
           "other_tags.geojson && building ot && attribute 'other_tags' is not hstore text",
           fc([poly("ot", SQ2).replace('"height": 8.0', '"other_tags": "\\"building:levels\\"=>\\"3\\" \\"roof:height\\"=>\\"2\\""')], BNG_CRS))
footprints("height_cubic_metres", "height_m3.geojson", 2,
           "height_m3.geojson && building m3 && attribute 'height' = '12 m3' is not a number",
           fc([poly("m3", SQ2, height='"12 m3"')], BNG_CRS))

# umbra sky: a TLE set of 1957 used in 2012 warns; CLI11 range errors say error: and exit 2.
old1 = tle_lines[1][:18] + "57277" + tle_lines[1][23:]
chk = sum(int(c) if c.isdigit() else (1 if c == "-" else 0) for c in old1[:68]) % 10
eph("tle_epoch_1957", "--tle", "epoch_1957.tle", tle_lines[0] + "\n" + old1[:68] + str(chk) + "\n" + tle_lines[2] + "\n", 0,
    "epoch_1957.tle && epoch 1957-10-04T && SGP4's accuracy degrades")
case("cli_range_merge_grade", 2, "error: && --merge-grade", "scene @B@/toml/name_traversal.toml --out @OUT@ --quiet --merge-grade 5")

# ---------------------------------------------------------------- the list
# Receivers and the transmitter are placed by umbra run only (umbra scene builds the scene without them).
RUN = {"toml_constellation_ephemeris_dev_zero", "toml_grid_spacing_tiny", "toml_grid_extent_huge", "toml_grid_memory_budget", "toml_transmitter_outside_terrain",
       "toml_transmitter_swapped_xy"}
cases = [(n, st, e, ("run " + a[len("scene "):]) if n in RUN else a) for n, st, e, a in cases]
with open(os.path.join(HERE, "cases.txt"), "w") as f:
    f.write("# Named broken inputs, run by tests/tools/test_broken_inputs.cpp (written by generate.py).\n"
            "# NAME | EXIT STATUS | SUBSTRINGS (all must appear in stderr + stdout, separated by &&) | UMBRA ARGUMENTS\n"
            "# @B@: this folder; @OUT@: a fresh output folder; @FIFO@: a named pipe the test creates (nothing writes to it).\n")
    for name, status, expect, args in cases:
        f.write("%s | %d | %s | %s\n" % (name, status, expect, args))
print(len(cases), "cases")
