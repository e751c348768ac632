// The constellation study's outputs: gnss.tif and its PNG maps, the receivers table, the series receivers' CSVs,
// time-series and sky plots, and the study's part of summary.json (summary.hpp; scenarios/README.md, GNSS study
// outputs).
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <map>

#include "internal/report_data.hpp"
#include "internal/study_stages.hpp"
#include "umbra/base/error.hpp"
#include "umbra/base/files.hpp"
#include "umbra/base/version.hpp"
#include "umbra/geo/crs.hpp"
#include "umbra/geo/ephemeris.hpp"
#include "umbra/geo/gnss_signals.hpp"
#include "umbra/scenarios/gnss_plots.hpp"
#include "umbra/scenarios/gnss_scene.hpp"
#include "umbra/scenarios/outputs.hpp"
#include "umbra/scenarios/summary.hpp"

namespace umbra::scenarios {

namespace {

/// `s` with every character but letters, digits, '-' and '_' replaced by '_' ("point" when empty): a file name part.
std::string safe_name(const std::string& s) {
    std::string out;
    for (char c : s) out += (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_') ? c : '_';
    return out.empty() ? "point" : out;
}

/// `v` with `decimals` decimals ("%.*f"); "" for NaN and infinities (an empty CSV field).
std::string fmt(double v, int decimals) {
    if (!std::isfinite(v)) return "";
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
    return buf;
}

/// The 2nd–98th percentile range of the finite values (for map colour scales).
std::pair<double, double> robust_range(const std::vector<float>& v, double floor_lo, double min_span) {
    std::vector<float> f;
    for (float x : v)
        if (std::isfinite(x)) f.push_back(x);
    if (f.empty()) return {floor_lo, floor_lo + min_span};
    std::sort(f.begin(), f.end());
    double lo = f[std::size_t(0.02 * double(f.size() - 1))], hi = f[std::size_t(0.98 * double(f.size() - 1))];
    lo = std::max(lo, floor_lo);
    if (hi - lo < min_span) hi = lo + min_span;
    return {lo, hi};
}

}  // namespace

namespace internal {

namespace {

namespace fs = std::filesystem;
using Record = std::function<void(const fs::path&)>;

/// gnss.tif (one band per figure over the receiver grid) and the PNG maps of availability, LOS count, PDOP and
/// multipath.
void write_maps(const Scenario& sc, const BuiltScene& scene, const ReceiverSet& rs,
                const std::vector<std::size_t>& chosen, const ReceiverFigures& figures, const fs::path& out,
                const Record& record, geo::RasterGrid* keep) {
    const auto& src = sc.source;
    const auto& gc = sc.gnss;
    const std::size_t n_rx = rs.positions.size();
    const auto& rx_avail = figures.availability_pct;
    const auto& rx_los = figures.mean_los;
    const auto& rx_nlos = figures.mean_nlos_only;
    const auto& rx_blocked = figures.mean_blocked;
    const auto& rx_pdop = figures.mean_pdop;
    const auto& rx_p95 = figures.p95_multipath_m;
    const auto& rx_cn0 = figures.mean_cn0_dbhz;
    geo::RasterGrid layers = rs.coverage.cells_only();
    auto layer = [&](const char* name, const char* unit, const std::vector<double>& v) {
        geo::RasterBand& band = layers.add_band(name, unit);
        for (std::size_t i = 0; i < n_rx; ++i)
            if (rs.cell[i] >= 0) band.values[std::size_t(rs.cell[i])] = float(v[i]);
    };
    layer("availability_pct", "%", rx_avail);
    layer("mean_los", "satellites", rx_los);
    layer("mean_nlos_only", "satellites", rx_nlos);
    layer("mean_blocked", "satellites", rx_blocked);
    layer("mean_pdop", "", rx_pdop);
    layer("p95_multipath_m", "m", rx_p95);
    layer("mean_cn0_dbhz", "dB-Hz", rx_cn0);
    // Multi-system studies: each system's satellites alone (band names end in the system's tag).
    for (const auto& fs : figures.per_system) {
        layer(("availability_pct_" + fs.name).c_str(), "%", fs.availability_pct);
        layer(("mean_los_" + fs.name).c_str(), "satellites", fs.mean_los);
        layer(("mean_pdop_" + fs.name).c_str(), "", fs.mean_pdop);
        layer(("p95_multipath_m_" + fs.name).c_str(), "m", fs.p95_multipath_m);
        layer(("mean_cn0_dbhz_" + fs.name).c_str(), "dB-Hz", fs.mean_cn0_dbhz);
    }
    const bool position = !figures.solution_pct.empty();
    if (position) {
        layer("solution_pct", "%", figures.solution_pct);
        layer("median_horizontal_error_m", "m", figures.median_horizontal_error_m);
        layer("p95_horizontal_error_m", "m", figures.p95_horizontal_error_m);
        layer("median_vertical_error_m", "m", figures.median_vertical_error_m);
        layer("p95_vertical_error_m", "m", figures.p95_vertical_error_m);
    }
    const std::vector<float>& l_avail = layers.band("availability_pct").values;
    const std::vector<float>& l_los = layers.band("mean_los").values;
    const std::vector<float>& l_pdop = layers.band("mean_pdop").values;
    const std::vector<float>& l_p95 = layers.band("p95_multipath_m").values;
    layers.metadata = {{"UMBRA_SCENARIO", sc.name}, {"UMBRA_VERSION", umbra::version_string},
                       {"WINDOW_UTC", geo::format_iso8601(src.start) + " to " + geo::format_iso8601(src.end)},
                       {"RECEIVER_HEIGHT_M", std::to_string(sc.receivers.height_m)},
                       {"NO_VALUE", "NoData: no receiver, or (mean_pdop) never 4 LOS satellites, (mean_cn0_dbhz, "
                                    "p95_multipath_m) never a received satellite"}};
    geo::GeoTiffLayout tiles;
    tiles.tiled = true;  // 256 × 256 tiles: GIS programs read a window without the whole file
    geo::write_geotiff((out / "gnss.tif").string(), layers, scene.grid.crs_wkt, tiles);
    record(out / "gnss.tif");
    if (keep) *keep = layers;
    const std::string name = sc.name.empty() ? std::string("umbra") : sc.name;
    const std::string window = geo::format_iso8601(src.start) + " to " + geo::format_iso8601(src.end);
    char what[128];
    std::snprintf(what, sizeof what, "%zu satellites, mask %g°", chosen.size(), src.elevation_mask_deg);
    write_map_png((out / "availability.png").string(), layers, l_avail,
                  name + " — availability (>= " + std::to_string(gc.min_los_satellites) + " LOS satellites), " +
                      window + ", " + what,
                  "%", 0, 100);
    record(out / "availability.png");
    double max_los = 1;
    for (double v : rx_los) max_los = std::max(max_los, v);
    write_map_png((out / "mean_los.png").string(), layers, l_los, name + " — mean number of LOS satellites, " + window,
                  "satellites", 0, std::ceil(max_los));
    record(out / "mean_los.png");
    const auto pr = robust_range(l_pdop, 1.0, 1.0);
    write_map_png((out / "mean_pdop.png").string(), layers, l_pdop,
                  name + " — mean PDOP over epochs with >= 4 LOS satellites (grey: never), " + window, "PDOP",
                  pr.first, pr.second, true);
    record(out / "mean_pdop.png");
    const auto mr = robust_range(l_p95, 0.0, 1.0);
    char mp_title[256];
    if (gc.chip_rate_given || figures.per_system.empty())
        std::snprintf(mp_title, sizeof mp_title,
                      " — 95th percentile |code multipath error|, chip rate %.4g MHz, E-L spacing %g chip, ",
                      gc.chip_rate_hz / 1e6, gc.correlator_spacing_chips);
    else  // several systems, each at its own signal's chip rate
        std::snprintf(mp_title, sizeof mp_title,
                      " — 95th percentile |code multipath error|, each signal's chip rate, E-L spacing %g chip, ",
                      gc.correlator_spacing_chips);
    write_map_png((out / "multipath_p95.png").string(), layers, l_p95, name + mp_title + window, "m", 0.0, mr.second);
    record(out / "multipath_p95.png");
    for (const auto& fs : figures.per_system) {
        const std::vector<float>& a = layers.band("availability_pct_" + fs.name).values;
        write_map_png((out / ("availability_" + fs.name + ".png")).string(), layers, a,
                      name + " — " + fs.name + " alone: availability (>= " + std::to_string(gc.min_los_satellites) +
                          " LOS satellites), " + window,
                      "%", 0, 100);
        record(out / ("availability_" + fs.name + ".png"));
        const std::vector<float>& d = layers.band("mean_pdop_" + fs.name).values;
        const auto dr = robust_range(d, 1.0, 1.0);
        write_map_png((out / ("mean_pdop_" + fs.name + ".png")).string(), layers, d,
                      name + " — " + fs.name + " alone: mean PDOP (grey: never 4 LOS satellites), " + window, "PDOP",
                      dr.first, dr.second, true);
        record(out / ("mean_pdop_" + fs.name + ".png"));
    }
    if (position) {
        for (const char* which : {"horizontal", "vertical"}) {
            const std::vector<float>& v = layers.band(std::string("p95_") + which + "_error_m").values;
            const auto er = robust_range(v, 0.0, 1.0);
            write_map_png((out / (std::string(which) + "_error_p95.png")).string(), layers, v,
                          name + " — 95th percentile " + which + " position error (single-point WLS), " + window, "m",
                          0.0, er.second);
            record(out / (std::string(which) + "_error_p95.png"));
        }
    }
}

/// gnss_receivers.csv: every receiver's position (scene CRS) and figures.
void write_receivers_table(const BuiltScene& scene, const ReceiverSet& rs, const ReceiverFigures& f,
                           const fs::path& out, const Record& record) {
    const std::size_t n_rx = rs.positions.size();
    std::string csv = "rx,name,x,y,z,availability_pct,mean_los,mean_nlos_only,mean_blocked,mean_pdop,"
                      "p95_multipath_m,mean_cn0_dbhz";
    for (const auto& fs : f.per_system)
        for (const char* c : {"availability_pct_", "mean_los_", "mean_pdop_", "p95_multipath_m_", "mean_cn0_dbhz_"})
            csv += "," + std::string(c) + fs.name;
    const bool position = !f.solution_pct.empty();
    if (position)
        csv += ",solution_pct,median_horizontal_error_m,p95_horizontal_error_m,median_vertical_error_m,"
               "p95_vertical_error_m";
    csv += "\n";
    for (std::size_t i = 0; i < n_rx; ++i) {
        const Vec3& p = rs.positions[i];
        csv += std::to_string(i) + "," + rs.names[i] + "," + fmt(p.x + scene.origin.x, 3) + "," +
               fmt(p.y + scene.origin.y, 3) + "," + fmt(p.z + scene.origin.z, 3) + "," +
               fmt(f.availability_pct[i], 2) + "," + fmt(f.mean_los[i], 3) + "," + fmt(f.mean_nlos_only[i], 3) + "," +
               fmt(f.mean_blocked[i], 3) + "," + fmt(f.mean_pdop[i], 3) + "," + fmt(f.p95_multipath_m[i], 3) + "," +
               fmt(f.mean_cn0_dbhz[i], 2);
        for (const auto& fs : f.per_system)
            csv += "," + fmt(fs.availability_pct[i], 2) + "," + fmt(fs.mean_los[i], 3) + "," + fmt(fs.mean_pdop[i], 3) +
                   "," + fmt(fs.p95_multipath_m[i], 3) + "," + fmt(fs.mean_cn0_dbhz[i], 2);
        if (position)
            csv += "," + fmt(f.solution_pct[i], 2) + "," + fmt(f.median_horizontal_error_m[i], 3) + "," +
                   fmt(f.p95_horizontal_error_m[i], 3) + "," + fmt(f.median_vertical_error_m[i], 3) + "," +
                   fmt(f.p95_vertical_error_m[i], 3);
        csv += "\n";
    }
    umbra::write_text_atomically((out / "gnss_receivers.csv").string(), csv);
    record(out / "gnss_receivers.csv");
}

/// Receiver i's rows, none where it has no entry (a series receiver that never saw a satellite has no series rows).
template <class Row>
const std::vector<Row>& rows_of(const std::map<std::size_t, std::vector<Row>>& rows, std::size_t i) {
    static const std::vector<Row> none;
    const auto it = rows.find(i);
    return it == rows.end() ? none : it->second;
}

/// The series receivers' time series: series_satellites.csv, series_epochs.csv, and per receiver its time-series
/// plot and its sky plot over the scene's obstruction mask.
void write_series(const Scenario& sc, const BuiltScene& scene, const StudyReceivers& receivers,
                  const geo::Ephemeris& ephemeris, const std::vector<geo::UtcTime>& epochs, const StudyTally& tally,
                  const fs::path& out, const Record& record) {
    const auto& src = sc.source;
    const auto& gc = sc.gnss;
    const ReceiverSet& rs = receivers.set;
    const std::vector<std::size_t>& series_rx = receivers.series;
    const auto& series = tally.series;
    const auto& epoch_rows = tally.epoch_rows;
    const std::size_t n_epochs = epochs.size();
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const int decimals = geo::time_label_decimals(src.start, src.step_s);  // a fractional start keeps its fraction
    if (!series_rx.empty()) {
        std::string sat_csv = "time_utc,receiver,sat,az_deg,el_deg,range_m,state,n_paths,path_gain_db,cn0_dbhz,"
                              "multipath_error_m,strongest_nlos_excess_delay_m\n";
        std::string ep_csv = "time_utc,receiver,n_los,n_nlos_only,n_blocked,available,gdop,pdop,hdop,vdop\n";
        static const char* state_name[3] = {"blocked", "LOS", "NLOS"};
        std::vector<double> hours(n_epochs);
        for (std::size_t e = 0; e < n_epochs; ++e) hours[e] = epochs[e].seconds_since(src.start) / 3600.0;
        for (std::size_t i : series_rx) {
            for (const auto& r : rows_of(series, i))
                sat_csv += geo::format_iso8601(epochs[r.epoch], decimals) + "," + rs.names[i] + "," +
                           ephemeris.satellites()[r.sat].label + "," + fmt(r.az_deg, 4) + "," + fmt(r.el_deg, 4) + "," +
                           fmt(r.range_m, 3) + "," + state_name[r.state] + "," + std::to_string(r.n_paths) + "," +
                           fmt(r.path_gain_db, 3) + "," + fmt(r.cn0_dbhz, 2) + "," + fmt(r.multipath_m, 3) + "," +
                           fmt(r.nlos_excess_m, 3) + "\n";
            SeriesPanel counts{"satellites", {{"LOS", {}}, {"NLOS only", {}}, {"blocked", {}}}, false};
            SeriesPanel dop{"PDOP", {{"PDOP", {}}, {"HDOP", {}}, {"VDOP", {}}}, false};
            SeriesPanel pos{"position error [m]", {{"horizontal", {}}, {"vertical", {}}}, false};
            const auto pit = tally.position_rows.find(i);
            if (pit != tally.position_rows.end())
                for (const PositionRow& r : pit->second) {
                    pos.series[0].y.push_back(r.valid ? std::hypot(r.error_m.x, r.error_m.y) : nan);
                    pos.series[1].y.push_back(r.valid ? std::fabs(r.error_m.z) : nan);
                }
            for (const auto& r : rows_of(epoch_rows, i)) {
                ep_csv += geo::format_iso8601(epochs[r.epoch], decimals) + "," + rs.names[i] + "," +
                          std::to_string(r.los) + "," + std::to_string(r.nlos) + "," + std::to_string(r.blocked) + "," +
                          (r.los >= gc.min_los_satellites ? "1" : "0") + "," + fmt(r.dop.gdop, 3) + "," +
                          fmt(r.dop.pdop, 3) + "," + fmt(r.dop.hdop, 3) + "," + fmt(r.dop.vdop, 3) + "\n";
                counts.series[0].y.push_back(r.los);
                counts.series[1].y.push_back(r.nlos);
                counts.series[2].y.push_back(r.blocked);
                dop.series[0].y.push_back(r.dop.pdop);
                dop.series[1].y.push_back(r.dop.hdop);
                dop.series[2].y.push_back(r.dop.vdop);
            }
            // Per satellite: multipath error and C/N0 over time (dots).
            std::map<std::size_t, std::size_t> sat_series;
            SeriesPanel mp{"code multipath error [m]", {}, true}, cn0{"C/N0 [dB-Hz]", {}, true};
            for (const auto& r : rows_of(series, i)) {
                auto it = sat_series.find(r.sat);
                if (it == sat_series.end()) {
                    it = sat_series.emplace(r.sat, mp.series.size()).first;
                    mp.series.push_back({ephemeris.satellites()[r.sat].id(), std::vector<double>(n_epochs, nan)});
                    cn0.series.push_back({ephemeris.satellites()[r.sat].id(), std::vector<double>(n_epochs, nan)});
                }
                mp.series[it->second].y[r.epoch] = r.multipath_m;
                cn0.series[it->second].y[r.epoch] = r.cn0_dbhz;
            }
            const std::string base = safe_name(rs.names[i]);
            write_time_series_png((out / ("series_" + base + ".png")).string(),
                                  (sc.name.empty() ? std::string("umbra") : sc.name) + " — receiver '" + rs.names[i] +
                                      "': satellites above " + fmt(src.elevation_mask_deg, 0) + "°, DOP, multipath, C/N0",
                                  "hours since " + geo::format_iso8601(src.start), hours,
                                  pit != tally.position_rows.end() ? std::vector<SeriesPanel>{counts, dop, mp, cn0, pos}
                                                                   : std::vector<SeriesPanel>{counts, dop, mp, cn0});
            record(out / ("series_" + base + ".png"));
            // Sky plot with the obstruction mask from this receiver.
            std::map<std::size_t, SkyTrack> tracks;
            for (const auto& r : rows_of(series, i)) {
                SkyTrack& t = tracks[r.sat];
                t.label = ephemeris.satellites()[r.sat].id();
                t.points.push_back({r.az_deg, r.el_deg, r.state == 1 ? 1 : 2});
            }
            std::vector<SkyTrack> list;
            for (auto& [s, t] : tracks) list.push_back(std::move(t));
            const SkyMask mask = sky_mask(scene, rs.positions[i]);
            write_sky_plot_png((out / ("sky_" + base + ".png")).string(),
                               "Sky from '" + rs.names[i] + "', " + geo::format_iso8601(src.start) + " to " +
                                   geo::format_iso8601(src.end) + " — grey: blocked by the scene",
                               &mask, list);
            record(out / ("sky_" + base + ".png"));
        }
        umbra::write_text_atomically((out / "series_satellites.csv").string(), sat_csv);
        record(out / "series_satellites.csv");
        umbra::write_text_atomically((out / "series_epochs.csv").string(), ep_csv);
        record(out / "series_epochs.csv");
        if (!tally.position_rows.empty()) {
            std::string pos_csv = "time_utc,receiver,n_used,solution,east_m,north_m,up_m,horizontal_m,vertical_m\n";
            for (std::size_t i : series_rx)
                for (const PositionRow& r : rows_of(tally.position_rows, i))
                    pos_csv += geo::format_iso8601(epochs[r.epoch], decimals) + "," + rs.names[i] + "," +
                               std::to_string(r.used) + "," + (r.valid ? "1" : "0") + "," + fmt(r.error_m.x, 4) +
                               "," + fmt(r.error_m.y, 4) + "," + fmt(r.error_m.z, 4) + "," +
                               fmt(r.valid ? std::hypot(r.error_m.x, r.error_m.y) : nan, 4) + "," +
                               fmt(r.valid ? std::fabs(r.error_m.z) : nan, 4) + "\n";
            umbra::write_text_atomically((out / "series_position.csv").string(), pos_csv);
            record(out / "series_position.csv");
        }
    }
}

}  // namespace

std::vector<std::string> write_study_outputs(const StudyResults& study, const fs::path& out, StageLog& log,
                                             geo::RasterGrid* maps) {
    std::vector<std::string> outputs;
    const Record record = [&outputs](const fs::path& p) { outputs.push_back(p.string()); };
    log.begin("writing outputs");
    if (study.receivers.set.grid_receivers > 0)
        write_maps(study.sc, study.scene, study.receivers.set, study.sats.chosen, study.figures, out, record, maps);
    write_receivers_table(study.scene, study.receivers.set, study.figures, out, record);
    write_series(study.sc, study.scene, study.receivers, *study.sats.ephemeris, study.sky.epochs, study.tally, out,
                 record);
    log.end();
    return outputs;
}

void write_study_summary(const StudyResults& study, const fs::path& out, const StageLog& log, double total_s,
                         RunResult& rr, const std::string& distributed) {
    const Scenario& sc = study.sc;
    const auto& src = sc.source;
    const auto& gc = sc.gnss;
    const auto& eph = study.sats.ephemeris;
    const StudyTally& tally = study.tally;
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const ReceiverFigures& f = study.figures;
    rr.receivers = study.receivers.set.positions.size();
    rr.los_fraction = tally.evaluations ? double(tally.los_evaluations) / double(tally.evaluations) : 0.0;

    // summary.json (summary.hpp): the shared sections, then what a study alone has.
    Summary summary = summary_for("gnss study", sc, study.scene);
    rr.certificate_ok = summary.certificate.passed;
    summary.inputs.source.ephemeris_kind = eph->kind();
    summary.inputs.trace = summary_trace(sc.trace);
    SummaryInputs::ReceiverModel model;
    model.min_los_satellites = gc.min_los_satellites;
    model.chip_rate_hz = gc.chip_rate_hz;
    model.correlator_spacing_chips = gc.correlator_spacing_chips;
    model.dll = "non-coherent early-minus-late power, ideal triangular correlation (infinite bandwidth)";
    model.noise_figure_db = gc.noise_figure_db;
    model.antenna_noise_temperature_k = gc.antenna_noise_temperature_k;
    model.antenna_gain_dbi = gc.antenna_gain_dbi;
    model.noise_density_dbw_hz = noise_density_dbw_hz(gc.antenna_noise_temperature_k, gc.noise_figure_db);
    summary.inputs.receiver_model = model;
    summary.timings.stages = log.timings();
    summary.timings.extra = {{"trace_s", std::round(tally.trace_s * 1000) / 1000},
                             {"aggregate_s", std::round(tally.aggregate_s * 1000) / 1000}};
    summary.timings.total_s = std::round(total_s * 1000) / 1000;
    summary.outputs = relative_outputs(out.string(), rr.outputs);

    StudyAggregates agg;
    agg.receivers = summary_receivers(sc, study.receivers.set);
    agg.receivers.series_receivers = study.receivers.series.size();
    for (std::size_t s : study.sats.chosen) {
        const auto& info = eph->satellites()[s];
        agg.satellites.push_back({info.name, info.id(), geo::system_name(info.system),
                                  src.eirp_given ? src.eirp_dbm - 30.0 : nominal_eirp_dbw(info.system)});
    }
    agg.skipped_and_problems = study.sats.problems;
    agg.epochs = study.sky.epochs.size();
    agg.satellite_epochs_above_mask = study.sky.visible_total;
    agg.mean_satellites_above_mask = double(study.sky.visible_total) / double(agg.epochs);
    auto mean_of = [&](const std::vector<double>& v) {
        double sum = 0;
        std::size_t n = 0;
        for (double x : v)
            if (std::isfinite(x)) sum += x, ++n;
        return n ? sum / double(n) : nan;
    };
    agg.mean_availability_pct = mean_of(f.availability_pct);
    agg.mean_los = mean_of(f.mean_los);
    agg.mean_nlos_only = mean_of(f.mean_nlos_only);
    agg.mean_blocked = mean_of(f.mean_blocked);
    agg.mean_pdop = mean_of(f.mean_pdop);
    agg.mean_p95_multipath_m = mean_of(f.p95_multipath_m);
    agg.mean_cn0_dbhz = mean_of(f.mean_cn0_dbhz);
    agg.los_fraction = rr.los_fraction;
    agg.evaluations = tally.evaluations;
    agg.traces = tally.traces;
    agg.line_of_sight_sweep = los_only(sc.trace);
    agg.evaluations_per_s = total_s > 0 ? double(tally.evaluations) / total_s : 0.0;
    agg.evaluations_per_trace_s = tally.trace_s > 0 ? double(tally.evaluations) / tally.trace_s : 0.0;
    for (std::size_t sy = 0; sy < f.per_system.size(); ++sy) {
        const char system = study.sats.systems[sy];
        StudyAggregates::System x;
        x.system = geo::system_name(system);
        x.signal = geo::open_signal(system).name;
        for (std::size_t s : study.sats.chosen) x.satellites += eph->satellites()[s].system == system;
        x.mean_availability_pct = mean_of(f.per_system[sy].availability_pct);
        x.mean_los = mean_of(f.per_system[sy].mean_los);
        x.mean_pdop = mean_of(f.per_system[sy].mean_pdop);
        x.mean_p95_multipath_m = mean_of(f.per_system[sy].p95_multipath_m);
        x.mean_cn0_dbhz = mean_of(f.per_system[sy].mean_cn0_dbhz);
        agg.per_system.push_back(x);
    }
    if (!f.solution_pct.empty()) {
        StudyAggregates::Position p;
        p.model = std::string("weighted least squares, one receiver clock per system, linearised at the true "
                              "position; pseudoranges: LOS and NLOS-only satellites with their code multipath error") +
                  (los_only(sc.trace) ? " (line of sight only: zero)" : "") +
                  (gc.pseudorange_noise ? ", plus seeded Gaussian noise of the sigma model" : ", no noise") +
                  "; weights 1/sigma^2, sigma^2 = (sigma_zenith/sin el)^2 + DLL thermal (C/N0)";
        p.mean_solution_pct = mean_of(f.solution_pct);
        p.mean_median_horizontal_error_m = mean_of(f.median_horizontal_error_m);
        p.mean_p95_horizontal_error_m = mean_of(f.p95_horizontal_error_m);
        p.mean_median_vertical_error_m = mean_of(f.median_vertical_error_m);
        p.mean_p95_vertical_error_m = mean_of(f.p95_vertical_error_m);
        agg.position_error = p;
    }
    summary.study = agg;
    if (sc.output.report) {
        write_study_report(study, out, summary, rr);
        summary.outputs = relative_outputs(out.string(), rr.outputs);
    }
    if (!distributed.empty()) summary.distributed = distributed;  // an MPI run (distributed.hpp)
    rr.outputs.push_back(write_summary(out.string(), summary));
}

}  // namespace internal

}  // namespace umbra::scenarios
