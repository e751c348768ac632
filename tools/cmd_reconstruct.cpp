// umbra reconstruct CONTOURS --out MESH [--report JSON] — closed surfaces from planar slice contours, or from a NIfTI
// label volume traced slice by slice (--labels, --step), with its fidelity against the voxels.
//
// The report: one object per stack, the fields of modeling::ReconstructReport; strings are written by nlohmann, the
// layout (one line per field group) and the numbers (ostream defaults, 6 significant digits) are fixed here.
#include <filesystem>
#include <iostream>
#include <memory>
#include <sstream>

#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "umbra/base/error.hpp"
#include "umbra/base/files.hpp"
#include "umbra/modeling/slices.hpp"
#include "umbra/modeling/slices_volume.hpp"
#include "umbra/scenarios/outputs.hpp"

namespace umbra::tools {
namespace {

struct ReconstructArgs {
    std::string contours, out, report, ends = "dome", stack, max_memory, labels, caps, outline = "midpoints";
    int step = 1;
    double threshold = 0.1;
    double simplify = modeling::ReconstructOptions{}.simplify_fraction;
    bool naive = false, quiet = false;
};

/// A JSON string literal (nlohmann's escaping; bytes that are not UTF-8 become U+FFFD).
std::string quoted(const std::string& s) {
    return nlohmann::json(s).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

std::string fidelity_json(const modeling::StackFidelity& f) {
    std::ostringstream j;
    j << ",\n     \"fidelity\": {\"mesh_volume\": " << f.mesh_volume << ", \"voxel_volume\": " << f.voxel_volume
      << ", \"volume_error\": " << f.volume_error << ", \"contour_volume\": " << f.contour_volume
      << ", \"contour_volume_error\": " << f.contour_volume_error << ", \"area_error_median\": " << f.area_error_median
      << ", \"area_error_max\": " << f.area_error_max << ", \"hausdorff_voxel_diagonals\": " << f.hausdorff
      << ", \"mean_distance_voxel_diagonals\": " << f.mean_distance << ", \"voxel_diagonal\": " << f.voxel_diagonal
      << "}";
    return j.str();
}

std::string report_json(const std::string& name, const modeling::ReconstructReport& r, const std::string& extra) {
    std::ostringstream j;
    auto b = [](bool v) { return v ? "true" : "false"; };
    j << "    {\"name\": " << quoted(name) << ", \"slices\": " << r.slices << ", \"contours\": " << r.contours
      << ", \"contour_vertices\": " << r.contour_vertices << ", \"added_vertices\": " << r.added_vertices
      << ", \"simplified_vertices\": " << r.simplified_vertices << ", \"simplify_tolerance\": "
      << r.simplify_tolerance_max
      << ",\n     \"mapping_groups\": {";
    bool first = true;
    for (const auto& [k, v] : r.groups) {
        j << (first ? "" : ", ") << quoted(k) << ": " << v;
        first = false;
    }
    j << "},\n     \"handles\": {\"0\": " << r.zero_handles << ", \"1\": " << r.one_handles << ", \"2\": "
      << r.two_handles << "}, \"discarded_hole_groups\": " << r.discarded_hole_groups
      << ", \"repaired_tetrahedra\": " << r.repaired_tetrahedra << ", \"split_vertices\": " << r.split_vertices
      << ", \"capped_groups\": " << r.capped_groups << ", \"staircase_joints\": " << r.staircase_joints
      << ", \"covered_groups\": " << r.covered_groups
      << ", \"lowered_caps\": " << r.lowered_caps
      << ",\n     \"vertices\": " << r.vertices << ", \"triangles\": " << r.triangles
      << ",\n     \"checks\": {\"closed\": " << b(r.closed) << ", \"manifold\": " << b(r.manifold)
      << ", \"oriented\": " << b(r.oriented) << ", \"self_intersection_free\": "
      << (r.self_intersection_checked ? b(r.self_intersection_free) : "null")
      << ", \"boundary_edges\": " << r.mesh.boundary_edges << ", \"non_manifold_edges\": "
      << r.mesh.non_manifold_edges << ", \"non_manifold_vertices\": " << r.mesh.non_manifold_vertices
      << ", \"t_junctions\": " << r.mesh.t_junctions << ", \"euler_characteristic\": " << r.mesh.euler_characteristic
      << "},\n     \"components\": [";
    for (std::size_t i = 0; i < r.components.size(); ++i) {
        const auto& c = r.components[i];
        j << (i ? ", " : "") << "{\"triangles\": " << c.triangles << ", \"euler_characteristic\": "
          << c.euler_characteristic << ", \"genus\": " << c.genus << ", \"closed\": " << b(c.closed) << "}";
    }
    j << "]" << extra << ",\n     \"warnings\": [";
    for (std::size_t i = 0; i < r.warnings.size(); ++i) j << (i ? ", " : "") << quoted(r.warnings[i]);
    j << "]}";
    return j.str();
}

int reconstruct_command(const ReconstructArgs& a) {
    apply_max_memory(a.max_memory);
    modeling::ReconstructOptions o;
    o.threshold = a.threshold;
    o.simplify_fraction = a.simplify;
    o.mapping_groups = !a.naive;
    if (a.ends == "dome") o.end_caps = modeling::EndCaps::dome;
    else if (a.ends == "flat") o.end_caps = modeling::EndCaps::flat;
    else if (a.ends == "open") o.end_caps = modeling::EndCaps::open;
    else throw InputError("--ends", "'" + a.ends + "' is not one of dome, flat, open");
    const std::string ext = std::filesystem::path(a.out).extension().string();
    if (ext != ".ply" && ext != ".obj" && ext != ".glb")
        throw InputError("--out", "'" + a.out + "': expected a .ply, .obj or .glb file name");
    // A NIfTI label volume is traced slice by slice (marching squares) into one stack of the --labels region.
    const bool volume_input = a.contours.size() > 4 && (a.contours.substr(a.contours.size() - 4) == ".nii" ||
                                                      (a.contours.size() > 7 &&
                                                       a.contours.substr(a.contours.size() - 7) == ".nii.gz"));
    // Caps: a label slice stands for its voxel slab (prism); smooth contours of an organ end in domes.
    const std::string caps = a.caps.empty() ? (volume_input ? "prism" : "dome") : a.caps;
    if (caps == "dome") o.caps = modeling::CapShape::dome;
    else if (caps == "prism") o.caps = modeling::CapShape::prism;
    else throw InputError("--caps", "'" + caps + "' is not one of dome, prism");
    modeling::LabelVolume volume;
    modeling::LabelTraceOptions trace;
    if (a.outline == "midpoints") trace.outline = modeling::LabelOutline::midpoints;
    else if (a.outline == "faces") trace.outline = modeling::LabelOutline::voxel_faces;
    else throw InputError("--outline", "'" + a.outline + "' is not one of midpoints, faces");
    std::vector<modeling::ContourStack> stacks;
    if (volume_input) {
        if (a.labels.empty()) throw InputError("--labels", "a label volume needs --labels (e.g. 4,5,6)");
        std::stringstream ls(a.labels);
        for (std::string item; std::getline(ls, item, ',');) {
            try {
                std::size_t used = 0;
                trace.labels.push_back(std::stoi(item, &used));
                if (used != item.size()) throw std::invalid_argument(item);
            } catch (const std::exception&) {
                throw InputError("--labels", "'" + item + "' is not an integer label");
            }
        }
        trace.slice_step = a.step;
        volume = modeling::read_nifti_labels(a.contours);
        stacks.push_back(modeling::trace_label_stack(volume, trace, "labels " + a.labels));
    } else {
        if (!a.labels.empty()) throw InputError("--labels", "only for a NIfTI label volume (.nii, .nii.gz)");
        stacks = modeling::read_contour_stacks(a.contours);
    }
    TriangleMesh all;
    std::vector<std::string> reports;
    bool ok = true;
    bool found = a.stack.empty();
    for (std::size_t s = 0; s < stacks.size(); ++s) {
        auto& st = stacks[s];
        if (!a.stack.empty() && st.name != a.stack) continue;
        found = true;
        const modeling::ContourStack input = volume_input ? st : modeling::ContourStack{};
        auto r = modeling::reconstruct_surface(st, o);
        const auto base = static_cast<std::uint32_t>(all.vertices.size());
        all.vertices.insert(all.vertices.end(), r.mesh.vertices.begin(), r.mesh.vertices.end());
        for (auto t : r.mesh.triangles) all.triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
        all.kind.insert(all.kind.end(), r.mesh.triangles.size(), SurfaceKind::wall);
        all.building.insert(all.building.end(), r.mesh.triangles.size(), static_cast<std::int32_t>(s));
        const auto& rep = r.report;
        // The exit status says whether every stack is a closed, oriented 2-manifold free of self-intersections; each
        // that is not is named on stderr with what failed and the reconstruction's own account of where.
        const bool stack_ok = rep.closed && rep.manifold && rep.oriented && rep.self_intersection_checked &&
                              rep.self_intersection_free;
        ok = ok && stack_ok;
        if (!stack_ok) {
            std::cerr << "umbra reconstruct: stack '" << st.name << "' is not a closed self-intersection-free manifold: "
                      << rep.mesh.boundary_edges << " boundary edges, " << rep.mesh.non_manifold_edges
                      << " non-manifold edges, " << rep.mesh.non_manifold_vertices << " non-manifold vertices, "
                      << rep.mesh.inconsistent_edges << " inconsistently oriented edges, self-intersections "
                      << (rep.self_intersection_checked ? (rep.self_intersection_free ? "none" : "found")
                                                        : "not checked")
                      << "\n";
            for (std::size_t w = 0; w < rep.warnings.size() && w < 20; ++w) std::cerr << "  " << rep.warnings[w] << "\n";
            for (std::size_t p = 0; p < rep.mesh.problems.size() && p < 20; ++p)
                std::cerr << "  " << rep.mesh.problems[p] << "\n";
        }
        std::string extra;
        if (volume_input) {
            const auto f = modeling::measure_fidelity(r.mesh, input, volume, trace);
            extra = fidelity_json(f);
            if (!a.quiet)
                std::cout << st.name << ": volume " << f.mesh_volume << " vs voxels " << f.voxel_volume << " ("
                          << 100 * f.volume_error << " %; vs the contours " << 100 * f.contour_volume_error
                          << " %), per-slice area error median " << 100 * f.area_error_median
                          << " % (max " << 100 * f.area_error_max << " %), Hausdorff " << f.hausdorff
                          << " and mean distance " << f.mean_distance << " voxel diagonals (" << f.voxel_diagonal
                          << ")\n";
        }
        if (!a.quiet) {
            long genus = 0;
            for (const auto& c : rep.components) genus += c.genus;
            std::cout << st.name << ": " << rep.slices << " slices, " << rep.contours << " contours, "
                      << rep.triangles << " triangles, " << rep.components.size() << " component(s), genus " << genus
                      << "; closed " << rep.closed << ", manifold " << rep.manifold << ", oriented " << rep.oriented
                      << ", self-intersection-free " << (rep.self_intersection_checked ? (rep.self_intersection_free ? "1" : "0") : "unchecked")
                      << (rep.capped_groups ? "; " + std::to_string(rep.capped_groups) + " group(s) capped instead of tiled (see the report)" : "")
                      << "\n";
        }
        reports.push_back(report_json(st.name, rep, extra));
    }
    if (!found) throw InputError(a.contours, "no stack named '" + a.stack + "'");
    if (ext == ".glb") scenarios::write_scene_glb(a.out, all);
    else modeling::write_mesh_file(a.out, all);
    if (!a.report.empty()) {
        std::ostringstream j;
        j << "{\n  \"input\": " << quoted(a.contours) << ",\n  \"mesh\": " << quoted(a.out)
          << ",\n  \"threshold\": " << a.threshold << ",\n  \"simplify\": " << a.simplify
          << ",\n  \"ends\": " << quoted(a.ends)
          << ",\n  \"mapping_groups\": " << (a.naive ? "false" : "true") << ",\n  \"stacks\": [\n";
        for (std::size_t i = 0; i < reports.size(); ++i) j << reports[i] << (i + 1 < reports.size() ? ",\n" : "\n");
        j << "  ]\n}\n";
        write_text_atomically(a.report, j.str());
    }
    if (!a.quiet) std::cout << "mesh: " << a.out << (a.report.empty() ? "" : ", report: " + a.report) << "\n";
    return ok ? exit_ok : exit_certificate_failed;
}

}  // namespace

void register_reconstruct(CLI::App& app, Action& action) {
    auto args = std::make_shared<ReconstructArgs>();
    CLI::App* cmd = app.add_subcommand(
        "reconstruct", "closed surface from planar slice contours (umbra text/JSON, DICOM RT-structure dumps)");
    cmd->add_option("contours", args->contours,
                    "contour file (format: modeling/include/umbra/modeling/slices.hpp), or a NIfTI label volume "
                    "(.nii, .nii.gz) traced slice by slice")
        ->required();
    cmd->add_option("--labels", args->labels, "label volume: the labels of the region, comma-separated (e.g. 4,5,6)");
    cmd->add_option("--step", args->step, "label volume: trace every N-th slice (1)")->check(CLI::PositiveNumber);
    cmd->add_option("--out", args->out, "mesh file: .ply, .obj or .glb")->required();
    cmd->add_option("--report", args->report, "JSON report: groups, handles, checks, genus per component");
    cmd->add_option("--threshold", args->threshold, "hole mapping tolerance of Algorithm 2, in [0, 0.5] (0.1)");
    cmd->add_option("--simplify", args->simplify,
                    "Douglas-Peucker tolerance as a fraction of the slice spacing, in [0, 0.1]; 0: off (0.002)");
    cmd->add_option("--ends", args->ends, "first/last slice: dome (default), flat or open");
    cmd->add_option("--caps", args->caps,
                    "caps of regions that end: dome (default for contour files) or prism (wall and flat lid holding "
                    "the slab; default for label volumes)");
    cmd->add_option("--outline", args->outline,
                    "label volume: midpoints (marching squares, default) or faces (the voxel faces: exact areas)");
    cmd->add_option("--stack", args->stack, "only the stack (ROI) of this name");
    cmd->add_flag("--naive", args->naive, "baseline: tile whole slices without mapping groups");
    cmd->add_flag("--quiet,-q", args->quiet, "no summary on stdout");
    add_max_memory_option(cmd, args->max_memory);
    cmd->callback([args, &action] { action = [args] { return reconstruct_command(*args); }; });
}

}  // namespace umbra::tools
