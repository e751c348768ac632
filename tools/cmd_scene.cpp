// umbra scene SCENARIO.toml --out DIR — the scenario's scene without tracing: glb, PLY, OBJ, Mitsuba 3 / Sionna RT,
// the local frame, and summary.json with the scene certificate.
#include <algorithm>
#include <filesystem>
#include <iostream>
#include <memory>

#include "commands.hpp"
#include "umbra/base/error.hpp"
#include "umbra/base/output_dir.hpp"
#include "umbra/geo/crs.hpp"
#include "umbra/modeling/buildings_report.hpp"
#include "umbra/modeling/scene_export.hpp"
#include "umbra/scenarios/outputs.hpp"
#include "umbra/scenarios/progress.hpp"
#include "umbra/scenarios/scene_build.hpp"
#include "umbra/scenarios/summary.hpp"

namespace umbra::tools {
namespace {

struct SceneArgs {
    std::string scenario, out, max_memory;
    bool decimate = false, no_decimate = false, quiet = false, clip = false, shape_per_building = false;
    double merge_grade = -1, max_vertical_error_m = -1;
};

int scene_command(const SceneArgs& a) {
    namespace fs = std::filesystem;
    apply_max_memory(a.max_memory);
    scenarios::Scenario sc = scenarios::parse_scenario(a.scenario);
    if (a.decimate) sc.scene.decimate = true;
    if (a.no_decimate) sc.scene.decimate = false;
    if (a.clip) sc.buildings.clip_at_border = true;
    if (a.merge_grade >= 0) sc.scene.merge_grade = a.merge_grade;
    if (a.max_vertical_error_m >= 0) sc.scene.max_vertical_error_m = a.max_vertical_error_m;
    // The output folder first (README.md, Outputs): created, proved writable and locked before any work.
    // Progress on stderr, like every command (stdout is for the result lines).
    scenarios::StageLog log(a.quiet);
    OutputFolder folder(a.out, sc.path, [&log](const std::string& text) { log.note(text); });

    scenarios::StageHooks hooks;
    hooks.begin = [&log](const std::string& name) { log.begin(name); };
    hooks.end = [&log] { log.end(); };
    hooks.note = [&log](const std::string& text) { log.note(text); };
    const auto built = scenarios::build_scene(sc, hooks);
    const auto& mesh = built->joined.mesh;
    const modeling::SceneMaterials materials = scenarios::export_materials(sc, *built);
    modeling::MitsubaOptions mitsuba;
    mitsuba.shape_per_building = a.shape_per_building;
    for (const auto& b : built->joined.buildings) mitsuba.building_ids.push_back(b.id);
    const fs::path out(a.out);
    scenarios::write_scene_glb((out / "scene.glb").string(), mesh);
    modeling::write_scene_ply((out / "scene.ply").string(), mesh);
    modeling::write_scene_obj((out / "scene.obj").string(), mesh, materials);
    const modeling::MitsubaExport exported =
        modeling::write_mitsuba_scene((out / "mitsuba").string(), mesh, materials, mitsuba, sc.source.frequency_hz);
    const std::size_t plys = exported.files.size() - 1;
    const std::string crs = geo::crs_name(built->grid.crs_wkt);
    modeling::write_scene_frame((out / "frame.json").string(), built->origin, crs, built->grid.crs_wkt,
                                built->convergence_deg);

    std::vector<std::string> written = {"scene.glb", "scene.ply", "scene.obj", "scene.mtl"};
    {
        for (const auto& f : exported.files) written.push_back("mitsuba/" + f);
        written.push_back("frame.json");
        if (!sc.buildings.footprints_path.empty()) {
            modeling::write_buildings_geojson((out / "buildings.geojson").string(), built->footprints,
                                              built->footprint_report.skipped, built->joined, crs);
            written.push_back("buildings.geojson");
        }
    }
    // summary.json: the schema of every command (umbra/scenarios/summary.hpp); the certificate decides the exit status.
    scenarios::Summary summary = scenarios::summary_for("scene", sc, *built);
    summary.timings.stages = log.timings();
    summary.timings.total_s = log.elapsed_s();
    summary.outputs = written;
    scenarios::write_summary(a.out, summary);
    folder.commit(summary.outputs);  // manifest.json, last
    const auto& cert = built->certificate;
    const bool ok = summary.certificate.passed;
    std::cout << "scene: " << mesh.triangle_count() << " triangles, " << cert.mesh.boundary_loops << " border loop(s), "
              << cert.mesh.t_junctions << " T-junctions, " << cert.self_intersections << " self-intersections, min angle "
              << cert.mesh.min_angle_deg << " deg";
    if (cert.vertical) std::cout << ", vertical error max " << cert.vertical->max_m << " m";
    if (cert.vertical && cert.vertical->surface_checked)
        std::cout << " at the nodes, " << cert.vertical->surface_max_m << " m over the surface";
    if (cert.hausdorff) std::cout << ", Hausdorff " << cert.hausdorff->symmetric_m << " m";
    std::cout << " -> certificate " << (ok ? "OK" : "NOT OK (see summary.json)") << "\nwrote " << a.out
              << " (glb, ply, obj, " << plys << " Mitsuba PLY, frame.json, summary.json)\n";
    return ok ? exit_ok : exit_certificate_failed;
}

}  // namespace

void register_scene(CLI::App& app, Action& action) {
    auto args = std::make_shared<SceneArgs>();
    CLI::App* cmd = app.add_subcommand("scene", "build, certify and export a scenario's scene without tracing");
    cmd->add_option("scenario", args->scenario, "scenario file (TOML, see scenarios/README.md)")->required();
    cmd->add_option("--out", args->out, "output folder")->required();
    cmd->add_flag("--decimate", args->decimate, "decimate (overrides [scene] decimate)");
    cmd->add_flag("--no-decimate", args->no_decimate, "do not decimate");
    cmd->add_option("--merge-grade", args->merge_grade, "[scene] merge_grade, in [0, 1]")->check(CLI::Range(0.0, 1.0));
    cmd->add_option("--max-vertical-error", args->max_vertical_error_m, "[scene] max_vertical_error_m, metres")
        ->check(CLI::PositiveNumber);
    cmd->add_flag("--clip", args->clip, "clip footprints crossing the DEM border (overrides buildings.on_border)");
    cmd->add_flag("--shape-per-building", args->shape_per_building,
                  "Mitsuba/Sionna export: one shape per building, named building-<footprint id>");
    cmd->add_flag("--quiet,-q", args->quiet, "no progress on stderr");
    add_max_memory_option(cmd, args->max_memory);
    cmd->callback([args, &action] { action = [args] { return scene_command(*args); }; });
}

}  // namespace umbra::tools
