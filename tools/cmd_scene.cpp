// umbra scene SCENARIO.toml --out DIR — the scenario's scene without tracing: glb, PLY, OBJ, Mitsuba 3 / Sionna RT,
// the local frame, and summary.json with the scene certificate.
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <memory>

#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "umbra/base/error.hpp"
#include "umbra/base/files.hpp"
#include "umbra/base/output_dir.hpp"
#include "umbra/base/version.hpp"
#include "umbra/geo/crs.hpp"
#include "umbra/modeling/scene_export.hpp"
#include "umbra/scenarios/outputs.hpp"
#include "umbra/scenarios/scene_build.hpp"

namespace umbra::tools {
namespace {

struct SceneArgs {
    std::string scenario, out, max_memory;
    bool decimate = false, no_decimate = false, quiet = false, clip = false;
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
    OutputFolder folder(a.out, sc.path, [](const std::string& text) { std::cerr << "[umbra] " << text << std::endl; });

    scenarios::StageHooks hooks;
    auto t0 = std::chrono::steady_clock::now();
    if (!a.quiet) {
        hooks.begin = [&](const std::string& name) {
            t0 = std::chrono::steady_clock::now();
            std::cout << name << " ... " << std::flush;
        };
        hooks.end = [&] {
            std::cout << std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() << " s\n";
        };
        hooks.note = [](const std::string& text) { std::cout << "  " << text << "\n"; };
    }
    const auto built = scenarios::build_scene(sc, hooks);
    const auto& mesh = built->joined.mesh;
    modeling::SceneMaterials materials;
    materials.by_kind = {sc.materials.terrain, sc.materials.walls, sc.materials.roofs};
    const fs::path out(a.out);
    scenarios::write_scene_glb((out / "scene.glb").string(), mesh);
    modeling::write_scene_ply((out / "scene.ply").string(), mesh);
    modeling::write_scene_obj((out / "scene.obj").string(), mesh, materials);
    const int plys = modeling::write_mitsuba_scene((out / "mitsuba").string(), mesh, materials);
    const std::string crs = geo::crs_name(built->grid.crs_wkt);
    modeling::write_scene_frame((out / "frame.json").string(), built->origin, crs, built->grid.crs_wkt,
                                built->convergence_deg);

    const auto& cert = built->certificate;
    const bool ok = cert.ok(sc.scene.decimate ? sc.scene.max_vertical_error_m : 0);
    // JSON through nlohmann only: every string (paths, CRS names) is escaped.
    nlohmann::ordered_json j;
    j["umbra_version"] = umbra::version_string;
    j["scenario"] = sc.path;
    j["crs"] = crs;
    j["origin_crs"] = {built->origin.x, built->origin.y, built->origin.z};
    j["buildings"] = {{"read", built->footprints.size()},
                      {"used", built->joined.buildings.size()},
                      {"merged_groups", built->joined.merged_groups},
                      {"rejected", built->joined.rejected.size()},
                      {"clipped", built->joined.clipped.size()}};
    if (const auto& d = built->decimation)
        j["decimation"] = {{"merge_grade", sc.scene.merge_grade},
                           {"max_vertical_error_m", sc.scene.max_vertical_error_m},
                           {"triangles_before", d->triangles_before},
                           {"polygons", d->polygons},
                           {"contours", d->contours},
                           {"triangles_after", d->triangles_after},
                           {"kept_polygons", d->kept_polygons}};
    j["outputs"] = {"scene.glb", "scene.ply", "scene.obj", "scene.mtl", "mitsuba/scene.xml", "frame.json"};
    j["certificate"] = nlohmann::ordered_json::parse(cert.to_json(2));
    umbra::write_text_atomically((out / "summary.json").string(), j.dump(2) + "\n");
    {
        std::vector<std::string> written = {"scene.glb", "scene.ply", "scene.obj", "scene.mtl", "mitsuba/scene.xml"};
        // write_mitsuba_scene writes one PLY per distinct material that has triangles.
        std::vector<std::string> with_triangles;
        for (auto k : mesh.kind) {
            const std::string& n = materials.by_kind[std::size_t(k)];
            if (std::find(with_triangles.begin(), with_triangles.end(), n) == with_triangles.end())
                with_triangles.push_back(n);
        }
        for (const auto& n : with_triangles) written.push_back("mitsuba/meshes/" + n + ".ply");
        written.push_back("frame.json");
        written.push_back("summary.json");
        folder.commit(written);  // manifest.json, last
    }
    if (!a.quiet) {
        std::cout << "scene: " << mesh.triangle_count() << " triangles, " << cert.mesh.boundary_loops
                  << " border loop(s), " << cert.mesh.t_junctions << " T-junctions, " << cert.self_intersections
                  << " self-intersections, min angle " << cert.mesh.min_angle_deg << " deg";
        if (cert.vertical) std::cout << ", vertical error max " << cert.vertical->max_m << " m";
        if (cert.hausdorff) std::cout << ", Hausdorff " << cert.hausdorff->symmetric_m << " m";
        std::cout << " -> certificate " << (ok ? "OK" : "NOT OK") << "\nwrote " << a.out << " (glb, ply, obj, "
                  << plys << " Mitsuba PLY, frame.json, summary.json)\n";
    }
    return ok ? 0 : 3;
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
    cmd->add_flag("--quiet,-q", args->quiet, "no progress on stdout");
    add_max_memory_option(cmd, args->max_memory);
    cmd->callback([args, &action] { action = [args] { return scene_command(*args); }; });
}

}  // namespace umbra::tools
