// report.html: written by umbra run and listed in its outputs, self-contained, deterministic, and — in headless
// Chromium, when it is installed — loads without an error, draws a scene that is not blank, and draws as many paths
// for each receiver it shows as paths.csv has for that receiver.
#include <zlib.h>

#include <algorithm>
#include <array>
#include <catch2/catch.hpp>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "support/errors.hpp"
#include "tools/cli_support.hpp"
#include "umbra/scenarios/report_html.hpp"
#include "umbra/scenarios/scenario.hpp"

namespace fs = std::filesystem;
using nlohmann::json;
using umbra::test::fresh_output_dir;
using umbra::test::run_tool;
using umbra::test::slurp;

namespace {

/// The text of the <script type="application/json" id="ID"> element of a page.
std::string json_block(const std::string& page, const std::string& id) {
    const std::string open = "<script type=\"application/json\" id=\"" + id + "\">";
    const auto a = page.find(open);
    if (a == std::string::npos) return "";
    const auto b = page.find("</script>", a);
    return page.substr(a + open.size(), b - a - open.size());
}

/// The page without its summary block (the only part with run-dependent figures: timings, the output folder).
std::string without_summary(std::string page) {
    const std::string s = json_block(page, "umbra-summary");
    const auto at = page.find(s);
    return page.erase(at, s.size());
}

/// paths.csv rows per rx.
std::map<std::size_t, std::size_t> paths_per_receiver(const fs::path& csv) {
    std::ifstream in(csv);
    std::string line;
    std::getline(in, line);  // header
    std::map<std::size_t, std::size_t> n;
    while (std::getline(in, line))
        if (!line.empty()) ++n[std::stoul(line.substr(0, line.find(',')))];
    return n;
}

/// A scenario file in `dir` for the small Taunton tile with absolute data paths, no named receiver, and `output`.
fs::path small_scenario_without_points(const fs::path& dir, const std::string& output) {
    fs::create_directories(dir);
    const std::string data = std::string(UMBRA_TEST_DATA_DIR) + "/taunton_small/";
    const fs::path p = dir / "scenario.toml";
    std::ofstream(p) << "version = 1\nname = \"report_test\"\n[terrain]\ndem = \"" << data << "dtm.tif\"\n"
                     << "[buildings]\nfootprints = \"" << data << "buildings.geojson\"\nid_attribute = \"ogc_fid\"\n"
                     << "default_height_m = 8.0\n[source]\nkind = \"satellite\"\nazimuth_deg = 135.0\n"
                     << "elevation_deg = 35.0\nfrequency_hz = 1575.42e6\neirp_dbm = 57.0\n"
                     << "[receivers]\ngrid_spacing_m = 10.0\nheight_m = 1.5\n[trace]\nreflections = true\n"
                     << "[output]\n" << output;
    return p;
}

std::string chromium_path() {
    if (const char* env = std::getenv("UMBRA_CHROMIUM")) return env;
    for (const char* p : {"/usr/bin/chromium", "/usr/bin/chromium-browser", "/usr/bin/google-chrome"})
        if (fs::exists(p)) return p;
    return "";
}

/// Runs headless Chromium with software WebGL (SwiftShader through ANGLE) on `page`; `what` is "--dump-dom" (stdout
/// to `out`) or "--screenshot=FILE". Returns the exit status.
int chromium(const std::string& exe, const fs::path& page, const std::string& what, const fs::path& out,
             const fs::path& profile) {
    const std::string cmd = "timeout 180 '" + exe + "' --headless=new --no-sandbox --disable-gpu --use-angle=swiftshader "
                            "--enable-unsafe-swiftshader --no-first-run --hide-scrollbars --force-device-scale-factor=1 "
                            "--window-size=1280,1000 --user-data-dir='" + profile.string() + "' " + what +
                            " 'file://" + fs::absolute(page).string() + "' > '" + out.string() + "' 2> '" +
                            out.string() + ".log'";
    const int raw = std::system(cmd.c_str());
    return WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
}

/// #umbra-status's text in a --dump-dom serialization (text-node escapes undone).
std::string status_text(const std::string& dom) {
    const auto a = dom.find("id=\"umbra-status\"");
    if (a == std::string::npos) return "";
    const auto b = dom.find('>', a), c = dom.find('<', b);
    std::string s = dom.substr(b + 1, c - b - 1), out;
    for (std::size_t i = 0; i < s.size(); ++i) {
        if (s.compare(i, 5, "&amp;") == 0) out += '&', i += 4;
        else if (s.compare(i, 4, "&lt;") == 0) out += '<', i += 3;
        else if (s.compare(i, 4, "&gt;") == 0) out += '>', i += 3;
        else if (s.compare(i, 6, "&quot;") == 0) out += '"', i += 5;
        else out += s[i];
    }
    return out;
}

/// An 8-bit RGB or RGBA PNG, decoded (zlib inflate, the five scanline filters of PNG 1.2 §6).
struct Image {
    int width = 0, height = 0, channels = 0;
    std::vector<std::uint8_t> pixels;
    std::array<std::uint8_t, 3> rgb(int x, int y) const {
        const std::size_t at = (std::size_t(y) * std::size_t(width) + std::size_t(x)) * std::size_t(channels);
        return {pixels[at], pixels[at + 1], pixels[at + 2]};
    }
};

Image read_png(const std::string& bytes) {
    Image im;
    REQUIRE(bytes.size() > 33);
    REQUIRE(bytes.compare(0, 8, "\x89PNG\r\n\x1a\n") == 0);
    auto u32 = [&](std::size_t at) {
        return std::uint32_t(std::uint8_t(bytes[at])) << 24 | std::uint32_t(std::uint8_t(bytes[at + 1])) << 16 |
               std::uint32_t(std::uint8_t(bytes[at + 2])) << 8 | std::uint32_t(std::uint8_t(bytes[at + 3]));
    };
    std::string idat;
    int depth = 0, colour = 0, interlace = 0;
    for (std::size_t at = 8; at + 12 <= bytes.size();) {
        const std::uint32_t len = u32(at);
        const std::string type = bytes.substr(at + 4, 4);
        if (type == "IHDR") {
            im.width = int(u32(at + 8)), im.height = int(u32(at + 12));
            depth = std::uint8_t(bytes[at + 16]), colour = std::uint8_t(bytes[at + 17]);
            interlace = std::uint8_t(bytes[at + 20]);
        } else if (type == "IDAT") {
            idat += bytes.substr(at + 8, len);
        }
        at += 12 + len;
    }
    REQUIRE(depth == 8);
    REQUIRE(interlace == 0);
    REQUIRE((colour == 2 || colour == 6));
    im.channels = colour == 2 ? 3 : 4;
    const std::size_t stride = std::size_t(im.width) * std::size_t(im.channels);
    std::vector<std::uint8_t> raw((stride + 1) * std::size_t(im.height));
    uLongf raw_len = uLongf(raw.size());
    REQUIRE(uncompress(raw.data(), &raw_len, reinterpret_cast<const Bytef*>(idat.data()), uLong(idat.size())) == Z_OK);
    REQUIRE(raw_len == raw.size());
    im.pixels.assign(stride * std::size_t(im.height), 0);
    const std::size_t bpp = std::size_t(im.channels);
    for (std::size_t y = 0; y < std::size_t(im.height); ++y) {
        const std::uint8_t filter = raw[y * (stride + 1)];
        const std::uint8_t* in = &raw[y * (stride + 1) + 1];
        std::uint8_t* row = &im.pixels[y * stride];
        const std::uint8_t* up = y ? &im.pixels[(y - 1) * stride] : nullptr;
        for (std::size_t x = 0; x < stride; ++x) {
            const int a = x >= bpp ? row[x - bpp] : 0, b = up ? up[x] : 0, c = (up && x >= bpp) ? up[x - bpp] : 0;
            int pred = 0;
            if (filter == 1) pred = a;
            else if (filter == 2) pred = b;
            else if (filter == 3) pred = (a + b) / 2;
            else if (filter == 4) {
                const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
                pred = pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
            }
            row[x] = std::uint8_t(in[x] + pred);
        }
    }
    return im;
}

}  // namespace

TEST_CASE("the display mesh keeps a small mesh and coarsens a large one within the budget", "[tools][report][mesh]") {
    // A 300 × 300 quad terrain (180 000 triangles) on a 1 m grid, z = a slope, and one wall triangle.
    umbra::TriangleMesh m;
    const int n = 300;
    for (int j = 0; j <= n; ++j)
        for (int i = 0; i <= n; ++i) m.vertices.push_back({double(i), double(j), 0.1 * i});
    auto at = [&](int i, int j) { return std::uint32_t(j * (n + 1) + i); };
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            m.triangles.push_back({at(i, j), at(i + 1, j), at(i + 1, j + 1)});
            m.triangles.push_back({at(i, j), at(i + 1, j + 1), at(i, j + 1)});
        }
    m.kind.assign(m.triangles.size(), umbra::SurfaceKind::terrain);
    const auto w = std::uint32_t(m.vertices.size());
    m.vertices.push_back({10, 10, 0}), m.vertices.push_back({20, 10, 0}), m.vertices.push_back({10, 10, 8});
    m.triangles.push_back({w, w + 1, w + 2});
    m.kind.push_back(umbra::SurfaceKind::wall);
    m.building.assign(m.triangles.size(), -1);

    const auto same = umbra::scenarios::make_display_mesh(m, 200000);
    CHECK(same.kinds.size() == m.triangles.size());
    CHECK(same.cluster_m == 0);
    CHECK(same.positions.size() == 3 * m.vertices.size());

    const auto coarse = umbra::scenarios::make_display_mesh(m, 20000);
    CHECK(coarse.kinds.size() <= 20000);
    CHECK(coarse.kinds.size() > 20000 / 4);  // grown by 25 % a step: not coarser than needed
    CHECK(coarse.source_triangles == m.triangles.size());
    CHECK(coarse.cluster_m > 1);
    CHECK(std::count(coarse.kinds.begin(), coarse.kinds.end(), std::uint8_t(umbra::SurfaceKind::wall)) == 1);
    // The coarse terrain spans the same ground and its vertices lie on the slope z = 0.1·x.
    float xmin = 1e9f, xmax = -1e9f, worst = 0;
    for (std::size_t v = 0; v < coarse.positions.size() / 3; ++v) {
        const float x = coarse.positions[3 * v], z = coarse.positions[3 * v + 2];
        xmin = std::min(xmin, x), xmax = std::max(xmax, x);
        if (!(z == 0 || z == 8)) worst = std::max(worst, std::abs(z - 0.1f * x));
    }
    CHECK(xmin < 0.1 * n * 0.1);
    CHECK(xmax > 0.9 * n);
    CHECK(worst < 1e-3);
    // Deterministic.
    const auto again = umbra::scenarios::make_display_mesh(m, 20000);
    CHECK(again.positions == coarse.positions);
    CHECK(again.indices == coarse.indices);
}

TEST_CASE("output.report: true by default, a boolean", "[tools][report][parser]") {
    const std::string dir = std::string(UMBRA_TEST_DATA_DIR) + "/scenarios";
    const std::string head = "version = 1\n[terrain]\ndem = \"data/dem.asc\"\n";
    using umbra::scenarios::parse_scenario_text;
    CHECK(parse_scenario_text(head, dir + "/inline.toml").output.report);
    CHECK_FALSE(parse_scenario_text(head + "[output]\nreport = false\n", dir + "/inline.toml").output.report);
    const std::string e = umbra::test::error_of([&] { parse_scenario_text(head + "[output]\nreport = 1\n", dir + "/inline.toml"); });
    CHECK(e.find("output.report") != std::string::npos);
    CHECK(e.find(":5:") != std::string::npos);
}

TEST_CASE("umbra run writes report.html: listed, self-contained, embedding summary.json, deterministic",
          "[tools][report]") {
    const fs::path out = fresh_output_dir("report-tx"), again = fresh_output_dir("report-tx-again");
    const std::string scenario = std::string(UMBRA_SCENARIOS_DIR) + "/../tests/golden/taunton_tx.toml";
    REQUIRE(run_tool("run " + scenario + " --out " + out.string() + " --quiet", "report-tx").status == 0);
    REQUIRE(run_tool("run " + scenario + " --out " + again.string() + " --quiet", "report-tx-again").status == 0);
    const std::string page = slurp(out / "report.html");
    REQUIRE(page.size() > 1000);
    // Listed in summary.json's outputs and in the folder's manifest.
    const json summary = json::parse(slurp(out / "summary.json"));
    CHECK(std::count(summary["outputs"].begin(), summary["outputs"].end(), "report.html") == 1);
    CHECK(slurp(out / "manifest.json").find("report.html") != std::string::npos);
    // Self-contained: no script, style or image from elsewhere.
    CHECK(page.find("<script src") == std::string::npos);
    CHECK(page.find("<link") == std::string::npos);
    CHECK(page.find("https://cdn") == std::string::npos);
    // The summary block is summary.json.
    CHECK(json::parse(json_block(page, "umbra-summary")) == summary);
    // Every path of the named receiver is in the data block, with its type.
    const json data = json::parse(json_block(page, "umbra-data"));
    const auto per_rx = paths_per_receiver(out / "paths.csv");
    REQUIRE(data["receivers"].size() == 1);
    CHECK(data["receivers"][0]["name"] == "street");
    const std::size_t street = data["receivers"][0]["rx"];
    CHECK(data["paths"].size() == per_rx.at(street));
    CHECK(data["mesh"]["triangles"] == summary["scene"]["triangles"]);  // within the budget: the scene as it is
    // The same run into another folder gives the same page but for the summary (timings, folder names).
    CHECK(without_summary(page) == without_summary(slurp(again / "report.html")));
}

TEST_CASE("report.html without named receivers shows the strongest and weakest, output.report = false writes none",
          "[tools][report]") {
    const fs::path dir = fresh_output_dir("report-nopoints");
    REQUIRE(run_tool("run " + small_scenario_without_points(dir / "in", "paths = true\n").string() + " --out " +
                         (dir / "out").string() + " --quiet",
                     "report-nopoints")
                .status == 0);
    const json data = json::parse(json_block(slurp(dir / "out" / "report.html"), "umbra-data"));
    const auto per_rx = paths_per_receiver(dir / "out" / "paths.csv");
    std::size_t strongest = 0, weakest = 0, expected_paths = 0;
    std::set<std::size_t> shown;
    for (const auto& r : data["receivers"]) {
        strongest += r["why"] == "strongest", weakest += r["why"] == "weakest";
        shown.insert(r["rx"].get<std::size_t>());
        expected_paths += per_rx.at(r["rx"].get<std::size_t>());
    }
    CHECK(strongest == 5);
    CHECK(weakest == 5);
    CHECK(shown.size() == 10);
    CHECK(data["paths"].size() == expected_paths);
    CHECK(data["sources"][0]["kind"] == "direction");

    const fs::path off = fresh_output_dir("report-off");
    REQUIRE(run_tool("run " + small_scenario_without_points(off / "in", "report = false\n").string() + " --out " +
                         (off / "out").string() + " --quiet",
                     "report-off")
                .status == 0);
    CHECK_FALSE(fs::exists(off / "out" / "report.html"));
    CHECK(slurp(off / "out" / "summary.json").find("report.html") == std::string::npos);
}

TEST_CASE("report.html in headless Chromium: no error, a scene on the canvas, every path of the shown receivers",
          "[tools][report][chromium]") {
    const std::string exe = chromium_path();
    if (exe.empty()) {
        WARN("SKIPPED: no Chromium (/usr/bin/chromium; Debian package chromium, or set UMBRA_CHROMIUM)");
        return;
    }
    const fs::path out = fresh_output_dir("report-chromium");
    const std::string scenario = std::string(UMBRA_SCENARIOS_DIR) + "/../tests/golden/taunton_tx.toml";
    REQUIRE(run_tool("run " + scenario + " --out " + (out / "run").string() + " --quiet", "report-chromium").status == 0);
    const fs::path page = out / "run" / "report.html";
    REQUIRE(chromium(exe, page, "--dump-dom", out / "dom.html", out / "profile") == 0);
    const std::string status_json = status_text(slurp(out / "dom.html"));
    INFO("status: " << status_json << "\nchromium log: " << out.string() << "/dom.html.log");
    REQUIRE_FALSE(status_json.empty());
    const json status = json::parse(status_json);
    // (a) the page ran to its end without an error (uncaught exceptions and console.error are both kept).
    CHECK(status["errors"].empty());
    REQUIRE(status["ready"] == true);
    std::string why;
    if (!umbra::scenarios::report_has_3d_view(&why)) {
        WARN("SKIPPED the 3-D checks: " << why);
        return;
    }
    REQUIRE(status["view3d"] == true);
    // (c) the hook's count of drawn polylines equals paths.csv's rows for every receiver shown.
    const auto per_rx = paths_per_receiver(out / "run" / "paths.csv");
    REQUIRE(status["receivers"].size() == 1);
    for (std::size_t k = 0; k < status["receivers"].size(); ++k) {
        const std::size_t rx = status["receivers"][k];
        CHECK(status["hook_counts"][k].get<std::size_t>() == per_rx.at(rx));
        CHECK(status["drawn_paths"][std::to_string(rx)].get<std::size_t>() == per_rx.at(rx));
    }
    // (b) the canvas region of a screenshot holds a rendered scene: many colours, mostly not the clear colour.
    const fs::path shot = out / "shot.png";
    REQUIRE(chromium(exe, page, "--screenshot=" + shot.string(), out / "shot.out", out / "profile") == 0);
    const Image im = read_png(slurp(shot));
    const int x0 = status["canvas"][0], y0 = status["canvas"][1], w = status["canvas"][2], h = status["canvas"][3];
    REQUIRE(w > 100);
    REQUIRE(h > 100);
    REQUIRE(x0 + w <= im.width);
    REQUIRE(y0 + h <= im.height);
    // An unrendered WebGL canvas reads black: the renderer's clear colour (#dfe6ea) proves a frame was drawn, and the
    // pixels of other colours that the scene covers a good part of it.
    std::set<std::uint32_t> colours;
    std::size_t not_background = 0, red = 0;
    for (int y = y0; y < y0 + h; ++y)
        for (int x = x0; x < x0 + w; ++x) {
            const auto c = im.rgb(x, y);
            colours.insert(std::uint32_t(c[0]) << 16 | std::uint32_t(c[1]) << 8 | c[2]);
            not_background += !(c[0] == 0xdf && c[1] == 0xe6 && c[2] == 0xea);
            red += c[0] > 180 && c[1] < 40 && c[2] < 40;  // the transmitter and the LOS path (#e41a1c, #d50000)
        }
    INFO("canvas " << w << "x" << h << ": " << colours.size() << " colours, " << not_background << " not background");
    const std::size_t area = std::size_t(w) * std::size_t(h);
    CHECK(colours.size() > 200);
    CHECK(area - not_background > area / 10);
    CHECK(not_background > area / 5);
    CHECK(red > 20);
}
