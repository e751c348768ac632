// The propagation study pipeline, as a few named stages joined by explicit data:
// read inputs → facet terrain → join buildings → add [[objects]] → certify mesh → build ray scene (scene_build.hpp)
// → place receivers → trace → write.
#include "umbra/scenarios/run.hpp"

#include <algorithm>
#include <chrono>
#include <future>
#include <cmath>
#include <complex>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>
#include <optional>
#include <sstream>

#include "internal/progress.hpp"
#include "internal/report_data.hpp"
#include "internal/run_outputs.hpp"
#include "umbra/base/constants.hpp"
#include "umbra/base/error.hpp"
#include "umbra/base/files.hpp"
#include "umbra/base/memory_budget.hpp"
#include "umbra/geo/crs.hpp"
#include "umbra/geo/raster.hpp"
#include "umbra/modeling/buildings.hpp"
#include "umbra/modeling/mesh_checks.hpp"
#include "umbra/modeling/terrain.hpp"
#include "umbra/raytrace/materials.hpp"
#include "umbra/raytrace/scene.hpp"
#include "umbra/raytrace/tracer.hpp"
#include "umbra/scenarios/adapters.hpp"
#include "umbra/scenarios/gnss_plots.hpp"
#include "umbra/scenarios/multi_source.hpp"
#include "umbra/scenarios/outputs.hpp"
#include "umbra/scenarios/run_results.hpp"
#include "umbra/base/output_dir.hpp"
#include "umbra/scenarios/scene_build.hpp"
#include "umbra/scenarios/study.hpp"
#include "umbra/scenarios/summary.hpp"
#include "umbra/scenarios/trajectory.hpp"

namespace umbra::scenarios {
namespace {

using internal::ProgressBar;
using Stages = internal::StageLog;

/// Free-space path gain [dB] at the receiver's distance from the source (plane wave: the range), matched antennas.
double free_space_db(const raytrace::Source& src, const Vec3& rx) { return free_space_gain_db(src, rx); }

/// Power sums of a receiver's paths by mechanism: coherent co / cross sums of the reflection-only and of the
/// diffraction paths, in dB (no_path_db when none).
struct MechanismPower {
    double refl_co = no_path_db, refl_cross = no_path_db, diff_co = no_path_db, diff_cross = no_path_db;
};
MechanismPower mechanism_power(const raytrace::ReceiverResult& r) {
    std::complex<double> rc = 0, rx = 0, dc = 0, dx = 0;
    for (const auto& p : r.paths) {
        if (p.type == raytrace::PathType::reflection) rc += p.amplitude, rx += p.amplitude_cross;
        if (p.type == raytrace::PathType::diffraction) dc += p.amplitude, dx += p.amplitude_cross;
    }
    return {power_db(std::norm(rc)), power_db(std::norm(rx)), power_db(std::norm(dc)), power_db(std::norm(dx))};
}

}  // namespace

namespace internal {

std::string receivers_csv_rows(const ReceiverSet& rs, const std::vector<raytrace::ReceiverResult>& results,
                               const std::vector<std::size_t>* which, const Vec3& origin, const raytrace::Source& src) {
    const std::size_t n = which ? which->size() : rs.positions.size();
    std::string out;
    out.reserve(n * 120);
    char line[512];
    for (std::size_t k = 0; k < n; ++k) {
        const std::size_t i = which ? (*which)[k] : k;
        const Vec3& p = rs.positions[i];
        const auto& r = results[k];
        const double rel = r.path_gain_db > no_path_db ? r.path_gain_db - free_space_db(src, p) : no_path_db;
        const double cross_dbm = r.cross_path_gain_db > no_path_db ? src.eirp_dbm + r.cross_path_gain_db : no_path_db;
        const std::string strongest = r.strongest_path >= 0 ? raytrace::path_type_name(r.paths[std::size_t(r.strongest_path)]) : "";
        const int m = std::snprintf(line, sizeof line, "%zu,%s,%.3f,%.3f,%.3f,%d,%zu,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%s\n", i,
                                    rs.names[i].c_str(), p.x + origin.x, p.y + origin.y, p.z + origin.z, r.los ? 1 : 0,
                                    r.paths.size(), r.path_gain_db, r.power_dbm, rel, r.power_dbm, cross_dbm,
                                    r.cross_path_gain_db, r.rms_delay_spread_s * 1e9, strongest.c_str());
        out.append(line, std::size_t(m));
    }
    return out;
}

}  // namespace internal

namespace {

std::string format_receivers_csv(const ReceiverSet& rs, const std::vector<raytrace::ReceiverResult>& results,
                                 const Vec3& origin, const raytrace::Source& src) {
    return internal::receivers_csv_header() + internal::receivers_csv_rows(rs, results, nullptr, origin, src);
}

/// paths.csv: one row per path; joins receivers.csv by `rx`. Points "x y z|x y z" in the scene CRS.
std::string format_paths_csv(const std::vector<raytrace::ReceiverResult>& results, const Vec3& origin,
                             const raytrace::RayScene& scene) {
    std::string out = "rx,path,type,length_m,delay_ns,excess_delay_ns,co_re,co_im,cross_re,cross_im,co_db,cross_db,"
                      "aod_az_deg,aod_el_deg,aoa_az_deg,aoa_el_deg,points,triangles,materials\n";
    char line[512];
    auto az_el = [](const Vec3& k, double& az, double& el) {
        // Direction the ray travels, as an azimuth (clockwise from grid north) and elevation.
        const AzimuthElevation a = direction_az_el(k);
        az = a.az_deg, el = a.el_deg;
    };
    for (std::size_t i = 0; i < results.size(); ++i)
        for (std::size_t k = 0; k < results[i].paths.size(); ++k) {
            const auto& p = results[i].paths[k];
            double a1, e1, a2, e2;
            az_el(p.departure, a1, e1);
            // Angle of arrival: where the wave comes from (opposite to its propagation).
            az_el(-p.arrival, a2, e2);
            std::string pts, tris, mats;
            for (const auto& it : p.interactions) {
                char b[128];
                std::snprintf(b, sizeof b, "%s%.3f %.3f %.3f", pts.empty() ? "" : "|", it.point.x + origin.x,
                              it.point.y + origin.y, it.point.z + origin.z);
                pts += b;
                tris += (tris.empty() ? "" : "|") + std::to_string(it.triangle);
                mats += (mats.empty() ? "" : "|") + scene.materials()[it.material].name;
            }
            const double co = std::norm(p.amplitude), cr = std::norm(p.amplitude_cross);
            const int n = std::snprintf(line, sizeof line, "%zu,%zu,%s,%.4f,%.4f,%.4f,%.6e,%.6e,%.6e,%.6e,%.3f,%.3f,%.2f,%.2f,%.2f,%.2f,",
                                        i, k, raytrace::path_type_name(p).c_str(), p.length_m, p.length_m / speed_of_light_m_s * 1e9,
                                        p.excess_delay_s * 1e9, p.amplitude.real(), p.amplitude.imag(),
                                        p.amplitude_cross.real(), p.amplitude_cross.imag(),
                                        co > 0 ? 10 * std::log10(co) : no_path_db, cr > 0 ? 10 * std::log10(cr) : no_path_db, a1, e1, a2, e2);
            out.append(line, std::size_t(n));
            out += pts + "," + tris + "," + mats + "\n";
        }
    return out;
}

/// cir.csv: the channel impulse response (one tap per path, by delay) of the chosen receivers.
std::string format_cir_csv(const ReceiverSet& rs, const std::vector<raytrace::ReceiverResult>& results,
                           const std::vector<std::size_t>& which) {
    std::string out = "rx,name,tap,delay_ns,excess_delay_ns,co_re,co_im,cross_re,cross_im,power_db,type\n";
    char line[384];
    for (std::size_t i : which) {
        std::vector<std::size_t> order(results[i].paths.size());
        for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
        std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return results[i].paths[a].length_m < results[i].paths[b].length_m; });
        for (std::size_t t = 0; t < order.size(); ++t) {
            const auto& p = results[i].paths[order[t]];
            const double w = std::norm(p.amplitude) + std::norm(p.amplitude_cross);
            const int n = std::snprintf(line, sizeof line, "%zu,%s,%zu,%.4f,%.4f,%.6e,%.6e,%.6e,%.6e,%.3f,%s\n", i, rs.names[i].c_str(), t,
                                        p.length_m / speed_of_light_m_s * 1e9, p.excess_delay_s * 1e9, p.amplitude.real(),
                                        p.amplitude.imag(), p.amplitude_cross.real(), p.amplitude_cross.imag(),
                                        w > 0 ? 10 * std::log10(w) : no_path_db, raytrace::path_type_name(p).c_str());
            out.append(line, std::size_t(n));
        }
    }
    return out;
}

void fill_coverage(ReceiverSet& rs, const std::vector<raytrace::ReceiverResult>& results) {
    geo::RasterGrid& g = rs.coverage;
    const char* names[4][2] = {{"path_gain_db", "dB"}, {"los", ""}, {"n_paths", ""}, {"power_dbm", "dBm"}};
    const std::size_t first = g.bands.size();
    for (const auto& nm : names) g.add_band(nm[0], nm[1]);
    for (std::size_t i = 0; i < rs.positions.size(); ++i) {
        if (rs.cell[i] < 0) continue;
        const auto c = std::size_t(rs.cell[i]);
        g.bands[first + 0].values[c] = float(results[i].path_gain_db);
        g.bands[first + 1].values[c] = results[i].los ? 1.0f : 0.0f;
        g.bands[first + 2].values[c] = float(results[i].paths.size());
        g.bands[first + 3].values[c] = float(results[i].power_dbm);
    }
}

/// Coverage bands 5… (scenarios/README.md and the main README's outputs table).
void add_multipath_bands(ReceiverSet& rs, const std::vector<raytrace::ReceiverResult>& results, const raytrace::Source& src) {
    geo::RasterGrid& g = rs.coverage;
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const char* names[9][2] = {{"cross_path_gain_db", "dB"}, {"rel_free_space_db", "dB"}, {"rms_delay_spread_ns", "ns"},
                               {"strongest_path_type", ""}, {"reflection_co_db", "dB"}, {"reflection_cross_db", "dB"},
                               {"diffraction_co_db", "dB"}, {"diffraction_cross_db", "dB"}, {"n_diffracted", ""}};
    const std::size_t first = g.bands.size();
    for (const auto& nm : names) g.add_band(nm[0], nm[1]);
    auto type_code = [](const raytrace::Path& p) {
        // 0 LOS, 1 R, 2 RR, 3 three or more reflections, 4 D, 5 R-D, 6 D-R, 7 other (a transmitted path: T, RT, …;
        // a diffusely scattered one).
        if (p.type == raytrace::PathType::scattering) return 7;
        const std::string t = raytrace::path_type_name(p);
        if (p.type == raytrace::PathType::transmission) return 7;
        return t == "LOS" ? 0 : t == "R" ? 1 : t == "RR" ? 2 : t.find('D') == std::string::npos ? 3 : t == "D" ? 4 : t == "RD" ? 5 : t == "DR" ? 6 : 7;
    };
    for (std::size_t i = 0; i < rs.positions.size(); ++i) {
        if (rs.cell[i] < 0) continue;
        const auto c = std::size_t(rs.cell[i]);
        const auto& r = results[i];
        const MechanismPower m = mechanism_power(r);
        std::size_t nd = 0;
        for (const auto& p : r.paths) nd += p.type == raytrace::PathType::diffraction;
        const float v[9] = {float(r.cross_path_gain_db),
                            float(r.path_gain_db > no_path_db ? r.path_gain_db - free_space_db(src, rs.positions[i]) : no_path_db),
                            float(r.rms_delay_spread_s * 1e9),
                            r.strongest_path >= 0 ? float(type_code(r.paths[std::size_t(r.strongest_path)])) : nan,
                            float(m.refl_co), float(m.refl_cross), float(m.diff_co), float(m.diff_cross), float(nd)};
        for (int b = 0; b < 9; ++b) g.bands[first + std::size_t(b)].values[c] = v[b];
    }
}

/// Coverage bands of the transmission mechanism (only when it runs: raytrace::transmission_active, so that scenes
/// without it keep their bands): the coherent co / cross sums of the paths that cross a wall or roof (T, TT, RT,
/// TR), their number; and `indoor` (1: a grid receiver inside a building, receivers.indoor) when there is one.
void add_transmission_bands(ReceiverSet& rs, const std::vector<raytrace::ReceiverResult>& results, bool transmission) {
    geo::RasterGrid& g = rs.coverage;
    const char* names[3][2] = {{"transmission_co_db", "dB"}, {"transmission_cross_db", "dB"}, {"n_transmitted", ""}};
    const std::size_t first = g.bands.size();
    if (transmission)
        for (const auto& nm : names) g.add_band(nm[0], nm[1]);
    const std::size_t indoor = rs.indoor.empty() ? 0 : g.bands.size();
    if (!rs.indoor.empty()) g.add_band("indoor", "");
    for (std::size_t i = 0; i < rs.positions.size(); ++i) {
        if (rs.cell[i] < 0) continue;
        const auto c = std::size_t(rs.cell[i]);
        std::complex<double> co = 0, cross = 0;
        std::size_t n = 0;
        for (const auto& p : results[i].paths)
            if (p.type == raytrace::PathType::transmission) co += p.amplitude, cross += p.amplitude_cross, ++n;
        if (transmission) {
            g.bands[first + 0].values[c] = float(power_db(std::norm(co)));
            g.bands[first + 1].values[c] = float(power_db(std::norm(cross)));
            g.bands[first + 2].values[c] = float(n);
        }
        if (indoor) g.bands[indoor].values[c] = float(rs.indoor[i]);
    }
}

/// Coverage bands of diffuse scattering (only when trace.scattering is on): the power sum of the scattering paths,
/// co- and cross-polar (ReceiverResult::diffuse_*), and their number.
void add_scattering_bands(ReceiverSet& rs, const std::vector<raytrace::ReceiverResult>& results) {
    geo::RasterGrid& g = rs.coverage;
    const std::size_t first = g.bands.size();
    g.add_band("scattering_co_db", "dB");
    g.add_band("scattering_cross_db", "dB");
    g.add_band("n_scattered", "");
    for (std::size_t i = 0; i < rs.positions.size(); ++i) {
        if (rs.cell[i] < 0) continue;
        const auto c = std::size_t(rs.cell[i]);
        std::size_t ns = 0;
        for (const auto& p : results[i].paths) ns += p.type == raytrace::PathType::scattering;
        g.bands[first + 0].values[c] = float(results[i].diffuse_path_gain_db);
        g.bands[first + 1].values[c] = float(results[i].diffuse_cross_path_gain_db);
        g.bands[first + 2].values[c] = float(ns);
    }
}

const char* polarization_name(raytrace::Source::Polarization p) {
    using P = raytrace::Source::Polarization;
    return p == P::vertical ? "vertical" : p == P::horizontal ? "horizontal" : p == P::slant ? "slant" : p == P::rhcp ? "RHCP" : "LHCP";
}

/// `what`: the quantity mapped ("path gain [dB]" for coverage.png).
std::string png_title(const Scenario& sc, const std::string& what = "path gain [dB]") {
    std::ostringstream os;
    os.precision(6);
    os << (sc.name.empty() ? std::string("umbra") : sc.name) << " — " << what << ", " << sc.source.frequency_hz / 1e6
       << " MHz, ";
    if (sc.source.kind == SourceConfig::Kind::satellite)
        os << "satellite az " << sc.source.azimuth_deg << "° el " << sc.source.elevation_deg << "°";
    else
        os << "transmitter at (" << sc.source.position.x << ", " << sc.source.position.y << ") +"
           << sc.source.height_above_ground_m << " m";
    return os.str();
}

}  // namespace

namespace internal {

std::string receivers_csv_header() {
    return "rx,name,x,y,z,los,n_paths,path_gain_db,power_dbm,rel_free_space_db,co_power_dbm,"
           "cross_power_dbm,cross_path_gain_db,rms_delay_spread_ns,strongest_path\n";
}

void fill_coverage_bands(const Scenario& sc, const raytrace::RayScene& scene, ReceiverSet& receivers,
                         const std::vector<raytrace::ReceiverResult>& results, const raytrace::Source& source,
                         const raytrace::TraceOptions& to) {
    fill_coverage(receivers, results);
    add_multipath_bands(receivers, results, source);
    const bool transmission = raytrace::transmission_active(scene, to);
    if (transmission || !receivers.indoor.empty()) add_transmission_bands(receivers, results, transmission);
    if (to.scattering) add_scattering_bands(receivers, results);
    mark_no_path(receivers.coverage);  // "no path" is no value; band path_category (outputs.hpp)
    receivers.coverage.metadata = coverage_metadata(sc);
}

/// The outputs of one traced source into `out` (run_outputs.hpp).
std::vector<std::size_t> write_trace_outputs(const std::filesystem::path& out, const Scenario& sc,
                                             const BuiltScene& built, ReceiverSet& receivers,
                                             const std::vector<raytrace::ReceiverResult>& results,
                                             const raytrace::Source& source, const raytrace::TraceOptions& to,
                                             RunResult& rr, const DistributedHooks* distributed) {
    namespace fs = std::filesystem;
    const geo::ElevationGrid& grid = built.grid;
    const Vec3 origin = built.origin;
    const raytrace::RayScene& scene = *built.ray_scene;
    fill_coverage_bands(sc, scene, receivers, results, source, to);
    const bool transmission = raytrace::transmission_active(scene, to);
    auto record = [&rr](const fs::path& p) { rr.outputs.push_back(p.string()); };
    // A distributed run of several tiles (distributed.hpp): the ranks wrote the tiles of coverage.tif and the pieces
    // of receivers.csv; rank 0 writes their VRT and joins the pieces instead.
    const bool tiled = distributed && distributed->tiled_layout && distributed->tiled_layout();
    if (distributed && distributed->more_outputs)
        for (const std::string& f : distributed->more_outputs(receivers.coverage, grid.crs_wkt)) record(f);
    // The whole-grid maps (PNG, QML, KMZ; coverage.tif in the single layout) on a thread beside receivers.csv and the
    // path tables: they read the same finished bands and results, each writes its own files, and their names are
    // recorded in the order of one thread (docs/cluster.md, "Where the time goes": rank 0's tail).
    auto write_maps = [&]() -> std::vector<std::string> {
        std::vector<std::string> files;
        if (receivers.grid_receivers > 0) {
            for (const std::string& f :
                 write_coverage_maps(out.string(), sc, receivers.coverage, grid.crs_wkt, png_title(sc), !tiled))
                files.push_back(f);
            // Mechanism maps (bands reflection_* / diffraction_*): the coherent sum of the reflected (R, RR, …) or the
            // diffracted (D, RD, DR) paths alone, co- and cross-polar.
            const auto& extra = receivers.coverage.bands;
            auto band = [&](const char* name) -> const std::vector<float>* {
                for (const auto& b : extra)
                    if (b.name == name) return &b.values;
                return nullptr;
            };
            struct MechanismMap {
                const char* band;
                const char* file;
                std::string what;
                const char* none;
                bool on;
            };
            // Co-polar: the receiving antenna's polarization; cross-polar: its orthogonal partner (tracer.hpp).
            using Pol = raytrace::Source::Polarization;
            const Pol rx_pol = source.receiver_polarization.value_or(source.polarization);
            const std::string co = std::string("co-polar (") + polarization_name(rx_pol) + ")";
            const std::string cross = std::string("cross-polar (") +
                                      (rx_pol == Pol::vertical     ? "horizontal"
                                       : rx_pol == Pol::horizontal ? "vertical"
                                       : rx_pol == Pol::slant      ? "slant −45°"
                                       : rx_pol == Pol::rhcp       ? "LHCP"
                                                                   : "RHCP") + ")";
            const std::string refl = "reflected paths (R, RR, ...), ", diff = "diffracted paths (D, RD, DR), ";
            const std::string trans = "paths through walls (T, TT, RT, TR), ";
            const std::string scat = "diffusely scattered paths (power sum), ";
            const MechanismMap maps[8] = {
                {"reflection_co_db", "coverage_reflection_co.png", refl + co + " path gain [dB]", "no reflected path or below −300 dB", to.reflections},
                {"reflection_cross_db", "coverage_reflection_cross.png", refl + cross + " path gain [dB]", "no reflected path or below −300 dB", to.reflections},
                {"diffraction_co_db", "coverage_diffraction_co.png", diff + co + " path gain [dB]", "no diffracted path or below −300 dB", to.diffraction},
                {"diffraction_cross_db", "coverage_diffraction_cross.png", diff + cross + " path gain [dB]", "no diffracted path or below −300 dB", to.diffraction},
                {"transmission_co_db", "coverage_transmission_co.png", trans + co + " path gain [dB]", "no transmitted path or below −300 dB", transmission},
                {"transmission_cross_db", "coverage_transmission_cross.png", trans + cross + " path gain [dB]", "no transmitted path or below −300 dB", transmission},
                {"scattering_co_db", "coverage_scattering_co.png", scat + co + " path gain [dB]", "no scattered path or below −300 dB", to.scattering},
                {"scattering_cross_db", "coverage_scattering_cross.png", scat + cross + " path gain [dB]", "no scattered path or below −300 dB", to.scattering}};
            // Co and cross of one mechanism share an automatic colour scale (a handedness flip reads off one bar).
            for (int m = 0; m < 8; m += 2) {
                if (!maps[m].on || !band(maps[m].band) || !band(maps[m + 1].band)) continue;
                const auto [lo, hi] = band_png_range({band(maps[m].band), band(maps[m + 1].band)});
                for (int k = m; k < m + 2; ++k) {
                    write_band_png((out / maps[k].file).string(), receivers.coverage, *band(maps[k].band),
                                   png_title(sc, maps[k].what), "dB", lo, hi, maps[k].none);
                    files.push_back((out / maps[k].file).string());
                }
            }
        }
        return files;
    };
    std::future<std::vector<std::string>> maps_written = std::async(std::launch::async, write_maps);
    const std::size_t maps_at = rr.outputs.size();  // the maps' names go here, before receivers.csv's
    if (tiled) distributed->join_receivers_csv((out / "receivers.csv").string());
    else umbra::write_text_atomically((out / "receivers.csv").string(), format_receivers_csv(receivers, results, origin, source));
    record(out / "receivers.csv");
    if (sc.output.paths.value_or(results.size() <= 10000)) {
        // The CSV is built in memory: ~200 characters a row plus ~40 a point (x y z|triangle|material).
        double rows = 0, points = 0;
        for (const auto& r : results) {
            rows += double(r.paths.size());
            for (const auto& p : r.paths) points += double(p.interactions.size());
        }
        check_memory(200.0 * rows + 40.0 * points, (out / "paths.csv").string(),
                     "paths.csv of " + std::to_string(std::size_t(rows)) + " rows (output.paths)");
        umbra::write_text_atomically((out / "paths.csv").string(), format_paths_csv(results, origin, scene));
        record(out / "paths.csv");
    }
    if (sc.output.geojson.value_or(sc.output.paths.value_or(results.size() <= 10000))) {
        umbra::write_text_atomically((out / "paths.geojson").string(),
                                     format_paths_geojson(path_features(results, receivers.positions, source, origin), grid.crs_wkt));
        record(out / "paths.geojson");
    }
    std::vector<std::size_t> which;  // the receivers of cir.csv
    for (std::size_t i = 0; i < receivers.names.size(); ++i)
        if (!receivers.names[i].empty()) which.push_back(i);
    if (which.empty() && results.size() <= 10000)
        for (std::size_t i = 0; i < results.size(); ++i) which.push_back(i);
    if (sc.output.cir) {
        double taps = 0;
        for (std::size_t i : which) taps += double(results[i].paths.size());
        check_memory(150.0 * taps, (out / "cir.csv").string(),
                     "cir.csv of " + std::to_string(std::size_t(taps)) + " taps (output.cir)");
        umbra::write_text_atomically((out / "cir.csv").string(), format_cir_csv(receivers, results, which));
        record(out / "cir.csv");
        if (!which.empty()) {
            // Power-delay profile of the first chosen receiver: one dot per path, co + cross power.
            const auto& r = results[which.front()];
            std::vector<double> x, y;
            for (const auto& p : r.paths) {
                const double w = std::norm(p.amplitude) + std::norm(p.amplitude_cross);
                x.push_back(p.excess_delay_s * 1e9);
                y.push_back(w > 0 ? 10 * std::log10(w) : std::numeric_limits<double>::quiet_NaN());
            }
            std::vector<std::size_t> order(x.size());
            for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
            std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return x[a] < x[b]; });
            std::vector<double> xs, ys;
            for (std::size_t k : order) xs.push_back(x[k]), ys.push_back(y[k]);
            SeriesPanel panel;
            panel.y_label = "path power [dB]";
            panel.series.push_back({"paths", ys});
            panel.dots = true;
            const std::string name = receivers.names[which.front()].empty() ? "rx " + std::to_string(which.front()) : receivers.names[which.front()];
            write_time_series_png((out / "pdp.png").string(), "power-delay profile, " + name, "excess delay [ns]", xs, {panel});
            record(out / "pdp.png");
        }
    }
    const std::vector<std::string> maps = maps_written.get();
    rr.outputs.insert(rr.outputs.begin() + std::ptrdiff_t(maps_at), maps.begin(), maps.end());
    return which;
}

}  // namespace internal

RunResult run_study(const Scenario& sc, const RunOptions& options) {
    if (sc.trajectory) return run_trajectory_study(sc, options);  // trajectory.hpp
    if (sc.source.kind == SourceConfig::Kind::constellation) return run_gnss_study(sc, options);  // study.hpp
    if (sc.sources.size() >= 2) return run_multi_source_study(sc, options);  // multi_source.hpp
    Stages stages(options.quiet);
    namespace fs = std::filesystem;
    // The output folder first: a folder that cannot be written or another run's lock stops before any work.
    // (A distributed run's worker rank writes nothing and opens no folder: rank 0 holds it.)
    std::optional<OutputFolder> folder;
    if (options.distributed.writes_outputs)
        folder.emplace(options.out_dir, sc.path, [&stages](const std::string& text) {
            if (!stages.quiet()) std::cerr << "[umbra] " << text << std::endl;
        });

    StageHooks hooks;
    hooks.begin = [&stages](const std::string& name) { stages.begin(name); };
    hooks.end = [&stages] { stages.end(); };
    hooks.note = [&stages](const std::string& text) {
        if (!stages.quiet()) std::cerr << "[umbra] " << text << std::endl;
    };
    // A worker rank of a distributed run writes no summary: it skips the certificate (the mesh is the same).
    SceneBuildOptions build;
    build.certify = options.distributed.writes_outputs;
    // Rank 0 of a distributed run certifies on a thread beside its work units (the others skip it), so that it starts
    // tracing with them (docs/cluster.md, "Where the time goes").
    build.defer_certificate = bool(options.distributed.trace);
    const std::unique_ptr<BuiltScene> built = build_scene(sc, hooks, build);
    const geo::ElevationGrid& grid = built->grid;
    const Vec3 origin = built->origin;
    const modeling::JoinResult& joined = built->joined;
    const raytrace::RayScene& scene = *built->ray_scene;

    stages.begin("placing receivers");
    ReceiverSet receivers = place_receivers(sc, grid, origin, joined.buildings);
    const raytrace::Source source = source_for(sc, *built);
    stages.end();

    stages.begin("tracing " + std::to_string(receivers.positions.size()) + " receivers");
    raytrace::TraceOptions to = trace_options(sc.trace);
    std::vector<raytrace::ReceiverResult> results;
    if (options.distributed.trace) {  // tiles over ranks (distributed.hpp)
        std::future<double> certificate;
        if (built->certificate_pending)
            certificate = std::async(std::launch::async, [&sc, &built] {
                const auto t = std::chrono::steady_clock::now();
                certify_built_scene(sc, *built);
                return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
            });
        // (A failing trace waits here for the certificate: the future's destructor joins its thread.)
        auto traced = options.distributed.trace(TraceRequest{scene, source, receivers, to, &sc, built.get()});
        if (certificate.valid()) {
            const double s = certificate.get();
            hooks.note("certified the scene mesh beside the work units (" + std::to_string(s) + " s)");
            hooks.note(certificate_line(*built));
        }
        stages.end();
        if (!traced) return {};
        results = std::move(*traced);
    } else {
        ProgressBar bar(options.quiet, "tracing");
        results = raytrace::trace(scene, source, receivers.positions, to,
                                  [&bar, &options](std::size_t done, std::size_t total) {
                                      if (options.poll) options.poll();
                                      bar(done, total);
                                  });
        stages.end();
    }

    stages.begin("writing outputs");
    const fs::path out(options.out_dir);
    RunResult rr;
    auto record = [&rr](const fs::path& p) { rr.outputs.push_back(p.string()); };
    std::vector<std::size_t> which =
        internal::write_trace_outputs(out, sc, *built, receivers, results, source, to, rr, &options.distributed);
    // (A distributed run of several ranks: the last rank wrote it while the others traced, the same bytes.)
    if (!options.distributed.scene_glb_written || !options.distributed.scene_glb_written())
        write_scene_glb((out / "scene.glb").string(), joined.mesh);
    record(out / "scene.glb");
    stages.end();

    // summary.json (summary.hpp): the shared sections, then the timings, the outputs and the coverage figures.
    std::size_t los = 0, total_paths = 0, without_path = 0;
    double gain_sum = 0;  // over the receivers with a path: "no path" is no value
    for (const auto& r : results) {
        los += r.los, total_paths += r.paths.size();
        if (r.paths.empty()) ++without_path;
        else gain_sum += r.path_gain_db;
    }
    const std::size_t with_path = results.size() - without_path;
    rr.receivers = results.size();
    rr.los_fraction = results.empty() ? 0.0 : double(los) / double(results.size());
    Summary summary = summary_for("run", sc, *built);
    rr.certificate_ok = summary.certificate.passed;
    summary.inputs.trace = summary_trace(sc.trace);
    summary.timings.stages = stages.timings();
    summary.timings.total_s = stages.elapsed_s();
    summary.outputs = relative_outputs(options.out_dir, rr.outputs);
    CoverageResults coverage;
    coverage.receivers = summary_receivers(sc, receivers);
    coverage.los_fraction = rr.los_fraction;
    coverage.mean_paths = results.empty() ? 0.0 : double(total_paths) / double(results.size());
    if (with_path) coverage.mean_path_gain_db = gain_sum / double(with_path);
    coverage.without_path = without_path;
    coverage.without_path_fraction = results.empty() ? 0.0 : double(without_path) / double(results.size());
    summary.coverage = coverage;
    if (sc.output.report) {
        internal::write_run_report(out, sc, *built, receivers, results, source, summary, rr);
        summary.outputs = relative_outputs(options.out_dir, rr.outputs);
    }
    if (options.distributed.summary_section) summary.distributed = options.distributed.summary_section();
    rr.outputs.push_back(write_summary(options.out_dir, summary));
    folder->commit(rr.outputs);  // manifest.json, last
    if (RunResults* keep = options.results) {
        keep->origin = origin;
        keep->crs_wkt = grid.crs_wkt;
        keep->positions = std::move(receivers.positions);
        keep->names = std::move(receivers.names);
        keep->cell = std::move(receivers.cell);
        keep->coverage = std::move(receivers.coverage);
        keep->source = source;
        keep->receivers = std::move(results);
        keep->material_names.clear();
        for (const auto& m : scene.materials()) keep->material_names.push_back(m.name);
        keep->cir_receivers = std::move(which);
        keep->figures.clear();
    }
    return rr;
}

}  // namespace umbra::scenarios
