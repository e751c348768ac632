// Step 6c of join_buildings: walls from the ground to the roof, step walls between roof cells of different heights
// and each cell's roof (CDT), sharing their vertices exactly.
#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

#include "internal/buildings_internal.hpp"
#include "internal/cdt.hpp"

namespace umbra::modeling::internal {
namespace {

// Needles of a triangulated cell: a cell edge that follows one member edge through several rounded intersection
// points is straight only up to the rounding (~1e-15 relative), and the CDT may join three such points into a
// triangle whose long edge passes within nanometres of its third vertex — a T-junction in all but name. Each such
// triangle (m, a, b), m within 1e-6 m (check_mesh's T-junction tolerance) of the inside of a–b, is flipped with its neighbour (b, a, q) across a–b into
// (m, a, q) and (m, q, b) when both are counter-clockwise; repeated until none is left (bounded).
// Returns the number of needles left (in a cell thinner than 1e-6 m every triangle is one).
std::size_t remove_needles(const std::vector<Vec2>& pts, std::vector<std::array<std::uint32_t, 3>>& tris) {
    auto needle = [&](std::uint32_t m, std::uint32_t a, std::uint32_t b) {
        const Vec2 pa = pts[a], pb = pts[b], pm = pts[m];
        const double s = dot(pm - pa, pb - pa) / dot(pb - pa, pb - pa);
        return s > 0 && s < 1 && point_segment_distance(pm, pa, pb) < 1e-6;
    };
    auto count = [&]() {
        std::size_t n = 0;
        for (const auto& t : tris) n += needle(t[0], t[1], t[2]) || needle(t[1], t[2], t[0]) || needle(t[2], t[0], t[1]);
        return n;
    };
    for (int pass = 0; pass < 16; ++pass) {
        std::map<std::pair<std::uint32_t, std::uint32_t>, std::size_t> by_edge;  // directed edge → triangle
        for (std::size_t t = 0; t < tris.size(); ++t)
            for (int k = 0; k < 3; ++k) by_edge[{tris[t][k], tris[t][(k + 1) % 3]}] = t;
        bool changed = false;
        std::vector<std::uint8_t> touched(tris.size(), 0);
        for (std::size_t t = 0; t < tris.size(); ++t) {
            if (touched[t]) continue;
            for (int k = 0; k < 3; ++k) {
                const std::uint32_t m = tris[t][k], a = tris[t][(k + 1) % 3], b = tris[t][(k + 2) % 3];
                const Vec2 pa = pts[a], pb = pts[b], pm = pts[m];
                if (!needle(m, a, b)) continue;
                const auto it = by_edge.find({b, a});
                if (it == by_edge.end() || touched[it->second]) continue;
                const std::size_t u = it->second;
                std::uint32_t q = tris[u][0];
                for (int j = 0; j < 3; ++j)
                    if (tris[u][j] != a && tris[u][j] != b) q = tris[u][j];
                if (orient(pm, pa, pts[q]) <= 0 || orient(pm, pts[q], pb) <= 0) continue;
                tris[t] = {m, a, q};
                tris[u] = {m, q, b};
                touched[t] = touched[u] = 1;
                changed = true;
                break;
            }
        }
        if (!changed) break;
    }
    return count();
}

}  // namespace

// Step 6c: walls from the ground vertices of each ring up to the roof of the cell behind them, step walls where
// two cells of different heights meet (from the lower roof up to the higher), and each cell's roof (CDT with
// courtyards). Every wall is a vertical panel over one planar edge whose two vertical sides carry every roof
// height met at that point in between, so walls, step walls and roofs share their vertices exactly (no
// T-junction, each edge in two triangles). `cells` empty: one flat roof over the whole outline. A stepped roof
// that cannot be built consistently adds nothing and returns false with `why`; for a flat roof the same checks
// only add diagnostics.
bool SceneBuilder::add_walls_and_roofs(const Candidate& b, const std::vector<std::vector<std::uint32_t>>& ground,
                         const std::vector<CellDraft>& stepped_cells, const JoinOptions& options, std::string& why) {
    const bool stepped = !stepped_cells.empty();
    const std::vector<CellDraft> flat{CellDraft{b.id, b.rings, b.height_m}};
    const std::vector<CellDraft>& cells = stepped ? stepped_cells : flat;
    bool failed = false;
    auto problem = [&](const std::string& text) {
        if (stepped) {
            if (!failed) why = text;
            failed = true;
        } else {
            result.diagnostics.push_back("building " + b.id + ": " + text);
        }
    };
    // Reference ground: the mean along the outer ring; no wall lower than min_wall_height_m (JoinOptions).
    double sum = 0, zmax = -1e300, zmin = 1e300;
    for (const auto v : ground[0]) sum += vertices[v].z;
    for (const auto& r : ground)
        for (const auto v : r) zmax = std::max(zmax, vertices[v].z), zmin = std::min(zmin, vertices[v].z);
    const double mean = sum / double(ground[0].size());
    auto roof_height = [&](double h) { return std::max(mean + h, zmax + options.min_wall_height_m); };

    // Planar points (by exact coordinates): the outline's ground points, then the cells' inner vertices.
    std::map<std::pair<double, double>, std::uint32_t> pid_of;
    std::vector<Vec2> P;
    std::vector<std::int64_t> ground_of;
    auto pid = [&](Vec2 p) {
        const auto [it, fresh] = pid_of.emplace(std::make_pair(p.x, p.y), std::uint32_t(P.size()));
        if (fresh) {
            P.push_back(p);
            ground_of.push_back(-1);
        }
        return it->second;
    };
    // chain[(a, e)]: the ground points from outline corner a up to (without) the next corner e.
    std::map<std::pair<std::uint32_t, std::uint32_t>, std::vector<std::uint32_t>> chain;
    std::map<std::pair<std::uint32_t, std::uint32_t>, bool> outline_edges;  // (p, q) consecutive on the ground: used?
    for (std::size_t k = 0; k < b.rings.size(); ++k) {
        const Ring& r = b.rings[k];
        const auto& seq = ground[k];
        std::vector<std::uint32_t> seq_pid(seq.size());
        for (std::size_t s = 0; s < seq.size(); ++s) {
            seq_pid[s] = pid(Vec2{vertices[seq[s]].x, vertices[seq[s]].y});
            ground_of[seq_pid[s]] = seq[s];
        }
        for (std::size_t s = 0; s < seq.size(); ++s) outline_edges[{seq_pid[s], seq_pid[(s + 1) % seq.size()]}] = false;
        std::vector<std::size_t> at(r.size() + 1, seq.size());
        for (std::size_t i = 0, s = 0; i < r.size(); ++i) {
            while (s < seq.size() && !same_xy(P[seq_pid[s]], r[i])) ++s;
            at[i] = s;
        }
        if (at[0] != 0 || at[r.size() - 1] >= seq.size()) {
            problem("the ground ring lost a corner near " + where(r[0]));
            continue;
        }
        for (std::size_t i = 0; i < r.size(); ++i)
            chain[{pid(r[i]), pid(r[(i + 1) % r.size()])}] =
                std::vector<std::uint32_t>(seq_pid.begin() + std::ptrdiff_t(at[i]), seq_pid.begin() + std::ptrdiff_t(at[i + 1]));
    }
    // The cells' rings as planar points, each edge split at every vertex lying on it: the outline's ground points
    // on outline edges, other cells' vertices on inner edges (where two cells of a third height's neighbours meet).
    std::vector<std::uint32_t> vertex_pids;
    for (const auto& r : b.rings)
        for (const auto& p : r) vertex_pids.push_back(pid(p));
    for (const auto& c : cells)
        for (const auto& r : c.rings)
            for (const auto& p : r) vertex_pids.push_back(pid(p));
    std::sort(vertex_pids.begin(), vertex_pids.end());
    vertex_pids.erase(std::unique(vertex_pids.begin(), vertex_pids.end()), vertex_pids.end());
    std::vector<double> z(cells.size());
    std::vector<std::vector<std::vector<std::uint32_t>>> cell_rings(cells.size());
    for (std::size_t c = 0; c < cells.size(); ++c) {
        z[c] = roof_height(cells[c].height_m);
        for (const auto& r : cells[c].rings) {
            std::vector<std::uint32_t> out;
            for (std::size_t i = 0; i < r.size(); ++i) {
                const std::uint32_t a = pid(r[i]), e = pid(r[(i + 1) % r.size()]);
                std::vector<std::uint32_t> sub{a};
                if (!chain.count({a, e})) {
                    std::vector<std::pair<double, std::uint32_t>> on;
                    const Vec2 pa = P[a], pe = P[e];
                    for (const std::uint32_t q : vertex_pids) {
                        if (q == a || q == e || point_segment_distance(P[q], pa, pe) >= 1e-7) continue;
                        const double t = dot(P[q] - pa, pe - pa) / dot(pe - pa, pe - pa);
                        if (t > 0 && t < 1) on.emplace_back(t, q);
                    }
                    std::sort(on.begin(), on.end());
                    for (const auto& x : on) sub.push_back(x.second);
                }
                sub.push_back(e);
                for (std::size_t j = 0; j + 1 < sub.size(); ++j) {
                    const auto it = chain.find({sub[j], sub[j + 1]});
                    if (it != chain.end()) out.insert(out.end(), it->second.begin(), it->second.end());
                    else out.push_back(sub[j]);
                }
            }
            cell_rings[c].push_back(std::move(out));
        }
    }
    // Roof heights met at each planar point, and the directed edges (material on the left) of each cell.
    std::vector<std::vector<double>> heights_at(P.size());
    std::map<std::pair<std::uint32_t, std::uint32_t>, std::size_t> edge_cell;
    for (std::size_t c = 0; c < cells.size(); ++c)
        for (const auto& r : cell_rings[c])
            for (std::size_t i = 0; i < r.size(); ++i) {
                heights_at[r[i]].push_back(z[c]);
                const std::uint32_t e = r[(i + 1) % r.size()];
                if (r[i] == e || !edge_cell.emplace(std::make_pair(r[i], e), c).second) {
                    problem("two roof cells run along the same edge the same way near " + where(P[r[i]]));
                }
            }
    for (auto& h : heights_at) {
        std::sort(h.begin(), h.end());
        h.erase(std::unique(h.begin(), h.end()), h.end());
    }
    std::map<std::pair<std::uint32_t, double>, std::uint32_t> lifted;
    auto at_height = [&](std::uint32_t p, double zz) {
        const auto [it, fresh] = lifted.emplace(std::make_pair(p, zz), std::uint32_t(vertices.size()));
        if (fresh) vertices.push_back(Vec3{P[p].x, P[p].y, zz});
        return it->second;
    };
    struct Tri {
        std::uint32_t a, b, c;
        SurfaceKind kind;
    };
    std::vector<Tri> tris;
    // Roofs: one CDT per cell; its triangles must cover the cell exactly, without added vertices.
    for (std::size_t c = 0; c < cells.size(); ++c) {
        std::vector<Vec2> pts;
        std::vector<std::uint32_t> ids;
        std::map<std::uint32_t, std::uint32_t> local;
        std::vector<std::array<std::uint32_t, 2>> cons;
        auto local_of = [&](std::uint32_t p) {
            const auto [it, fresh] = local.emplace(p, std::uint32_t(ids.size()));
            if (fresh) {
                ids.push_back(p);
                pts.push_back(P[p]);
            }
            return it->second;
        };
        double cell_area = 0;
        std::size_t n_total = 0;
        for (const auto& r : cell_rings[c]) {
            for (std::size_t i = 0; i < r.size(); ++i) {
                cons.push_back({local_of(r[i]), local_of(r[(i + 1) % r.size()])});
                cell_area += 0.5 * (P[r[i]].x * P[r[(i + 1) % r.size()]].y - P[r[(i + 1) % r.size()]].x * P[r[i]].y);
            }
            n_total += r.size();
        }
        const internal::CdtResult cdt = internal::constrained_delaunay(pts, cons);
        double roof_area = 0;
        std::size_t roof_tris = 0;
        std::vector<std::array<std::uint32_t, 3>> roof;
        for (const auto& t : cdt.triangles)
            if (t.nesting % 2 == 1) roof.push_back(t.v);  // odd nesting: inside the outer ring, outside every courtyard
        const std::size_t needles = remove_needles(pts, roof);
        if (needles && stepped) problem("roof cell " + cells[c].id + " is thinner than 1e-6 m near " + where(pts[0]));
        for (const auto& t : roof) {
            tris.push_back({at_height(ids[t[0]], z[c]), at_height(ids[t[1]], z[c]), at_height(ids[t[2]], z[c]),
                            SurfaceKind::roof});
            roof_area += 0.5 * orient(pts[t[0]], pts[t[1]], pts[t[2]]);
            ++roof_tris;
        }
        // A CDT of simple rings without added points has n + 2h − 2 triangles (Euler); pinched cell rings
        // (cells meeting in a point) have fewer, so stepped cells are checked by area instead.
        const std::size_t expected = n_total + 2 * (cell_rings[c].size() - 1) - 2;
        const bool bad_count = !stepped && roof_tris != expected;
        if (cdt.added_vertices || bad_count || std::abs(roof_area - cell_area) > 1e-9 * std::max(1.0, cell_area)) {
            std::ostringstream os;
            os << "roof" << (stepped ? " cell " + cells[c].id : std::string()) << " has " << roof_tris
               << " triangles (expected " << expected << ") of " << roof_area << " m2 (cell: " << cell_area
               << " m2), CGAL added " << cdt.added_vertices << " vertices";
            problem(os.str());
        }
    }
    // Walls: a vertical panel over each cell edge whose other side is lower (another cell, or the ground).
    auto column = [&](std::uint32_t p, std::uint32_t bottom, double z_lo, double z_hi) {
        std::vector<std::uint32_t> col{bottom};
        for (const double h : heights_at[p])
            if (h > z_lo && h < z_hi) col.push_back(at_height(p, h));
        col.push_back(at_height(p, z_hi));
        return col;
    };
    // Panel over a → e (the higher side on its left: it faces the lower side), its two vertical sides zipped
    // together from the bottom: every triangle has a side on one vertical and a corner on the other.
    auto panel = [&](const std::vector<std::uint32_t>& A, const std::vector<std::uint32_t>& B) {
        std::size_t i = 0, j = 0;
        while (i + 1 < A.size() || j + 1 < B.size()) {
            if (j + 1 < B.size() && (i + 1 == A.size() || vertices[B[j + 1]].z <= vertices[A[i + 1]].z)) {
                tris.push_back({A[i], B[j], B[j + 1], SurfaceKind::wall});
                ++j;
            } else {
                tris.push_back({A[i], B[j], A[i + 1], SurfaceKind::wall});
                ++i;
            }
        }
    };
    for (const auto& [key, c] : edge_cell) {
        const auto [a, e] = key;
        const auto other = edge_cell.find({e, a});
        if (other != edge_cell.end()) {
            const double lo = z[other->second];
            if (z[c] > lo) panel(column(a, at_height(a, lo), lo, z[c]), column(e, at_height(e, lo), lo, z[c]));
            continue;
        }
        const auto outline = outline_edges.find(key);
        if (outline == outline_edges.end() || outline->second) {
            problem("a roof cell edge is neither on the outline nor shared with another cell near " + where(P[a]));
            continue;
        }
        outline->second = true;
        const auto ga = std::uint32_t(ground_of[a]), ge = std::uint32_t(ground_of[e]);
        panel(column(a, ga, vertices[ga].z, z[c]), column(e, ge, vertices[ge].z, z[c]));
    }
    for (const auto& [key, used] : outline_edges)
        if (!used) {
            problem("the roof cells leave the outline uncovered near " + where(P[key.first]));
            break;
        }
    if (failed) return false;

    PlacedBuilding pb;
    pb.id = b.id;
    pb.rings = b.rings;
    pb.base_z = zmin;
    pb.height_m = b.height_m;
    pb.roof_z = *std::max_element(z.begin(), z.end());
    if (stepped)
        for (std::size_t c = 0; c < cells.size(); ++c)
            pb.cells.push_back(RoofCell{cells[c].id, cells[c].rings, z[c], cells[c].height_m});
    const std::int32_t owner = std::int32_t(result.buildings.size());
    for (const auto& t : tris) add_tri(t.a, t.b, t.c, t.kind, owner);
    result.buildings.push_back(std::move(pb));
    return true;
}

}  // namespace umbra::modeling::internal
