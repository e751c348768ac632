// Steps 5, 6a and 6b of join_buildings: the ground vertices along each outline (footprint vertices and crossings,
// on the terrain's own surface), the uncut terrain triangles kept unless under a building, and the cut ones
// re-triangulated (CDT) along the footprint edges.
#include <algorithm>
#include <cmath>
#include <sstream>

#include "internal/buildings_internal.hpp"
#include "internal/cdt.hpp"
#include "internal/segment_index.hpp"

namespace umbra::modeling::internal {

// Step 5: ground vertices of building `bi`, one per footprint vertex and one per crossing; returns the ordered
// ground vertices of each ring.
std::vector<std::vector<std::uint32_t>> SceneBuilder::commit_ground(std::int32_t bi, const Candidate& b, const Placement& pl) {
    std::vector<std::vector<std::uint32_t>> ground;
    for (std::size_t k = 0; k < b.rings.size(); ++k) {
        const Ring& r = b.rings[k];
        std::vector<std::uint32_t> corner(r.size());
        for (std::size_t i = 0; i < r.size(); ++i) {
            const std::size_t t = std::size_t(pl.vertex_triangle[k][i]);
            corner[i] = std::uint32_t(vertices.size());
            vertices.push_back(Vec3{r[i].x, r[i].y, loc.height_in(t, r[i])});
            auto& ct = cut[std::uint32_t(t)];
            ct.points.push_back(corner[i]);
        }
        std::vector<std::uint32_t> seq;
        for (std::size_t i = 0; i < r.size(); ++i) {
            std::uint32_t prev = corner[i];
            seq.push_back(prev);
            const auto& cross = pl.crossings[k][i];
            for (std::size_t j = 0; j <= cross.size(); ++j) {
                std::uint32_t next;
                if (j < cross.size()) {
                    next = std::uint32_t(vertices.size());
                    vertices.push_back(cross[j].p);
                    edge_splits[cross[j].edge].emplace_back(cross[j].t, next);
                    seq.push_back(next);
                } else {
                    next = corner[(i + 1) % r.size()];
                }
                auto& ct = cut[std::uint32_t(pl.piece_tri[k][i][j])];
                ct.segments.push_back({prev, next});
                if (ct.buildings.empty() || ct.buildings.back() != bi)
                    ct.buildings.push_back(bi);
                prev = next;
            }
        }
        ground.push_back(std::move(seq));
    }
    return ground;
}

// Step 6a: uncut terrain triangles, kept unless under a building.
void SceneBuilder::keep_uncut_terrain(const std::vector<Candidate>& placed) {
    const GridFrame& g = loc.g;
    std::vector<std::uint8_t> removed(terrain.mesh.triangles.size(), 0);
    for (const auto& kv : cut) removed[kv.first] = 1;
    for (const auto& b : placed) {
        const PolygonIndex under(b.rings);  // point_in_polygon(b.rings, .) in O(log n) a query
        const int c0 = std::max(0, int(std::floor(g.u(b.lo.x)))), c1 = std::min(g.cols - 2, int(std::floor(g.u(b.hi.x))));
        const int r0 = std::max(0, int(std::floor(g.w(b.hi.y)))), r1 = std::min(g.rows - 2, int(std::floor(g.w(b.lo.y))));
        for (int rr = r0; rr <= r1; ++rr)
            for (int cc = c0; cc <= c1; ++cc) {
                const std::size_t cell = std::size_t(rr) * std::size_t(g.cols - 1) + std::size_t(cc);
                for (int m = 0; m < 2; ++m) {
                    const std::int64_t t = terrain.cell_triangles[2 * cell + m];
                    if (t < 0 || removed[std::size_t(t)]) continue;
                    const auto& tri = terrain.mesh.triangles[std::size_t(t)];
                    const Vec3 c3 = (vertices[tri[0]] + vertices[tri[1]] + vertices[tri[2]]) / 3.0;
                    if (under.contains({c3.x, c3.y})) {
                        removed[std::size_t(t)] = 1;
                        ++result.removed_terrain_triangles;
                    }
                }
            }
    }
    for (std::size_t t = 0; t < terrain.mesh.triangles.size(); ++t)
        if (!removed[t]) add_tri(terrain.mesh.triangles[t][0], terrain.mesh.triangles[t][1], terrain.mesh.triangles[t][2],
                                 SurfaceKind::terrain, -1);
}

// Step 6b: cut terrain triangles, re-triangulated (CDT of the boundary with the split vertices of its edges and the
// footprint pieces inside); sub-triangles under a building dropped.
void SceneBuilder::retriangulate_cut(const std::vector<Candidate>& placed) {
    std::vector<std::uint32_t> ids;
    std::vector<Vec2> pts;
    std::vector<std::array<std::uint32_t, 2>> cons;
    std::unordered_map<std::uint32_t, std::uint32_t> local;
    // Deterministic order (the map's iteration order is not).
    std::vector<std::uint32_t> cut_ids;
    cut_ids.reserve(cut.size());
    for (const auto& kv : cut) cut_ids.push_back(kv.first);
    std::sort(cut_ids.begin(), cut_ids.end());
    std::vector<PolygonIndex> footprint;  // point_in_polygon(placed[i].rings, .) in O(log n) a query
    footprint.reserve(placed.size());
    for (const auto& b : placed) footprint.emplace_back(b.rings);
    for (const std::uint32_t t : cut_ids) {
        const CutTriangle& ct = cut[t];
        ids.clear(), pts.clear(), cons.clear(), local.clear();
        auto local_of = [&](std::uint32_t v) {
            auto it = local.find(v);
            if (it != local.end()) return it->second;
            const std::uint32_t i = std::uint32_t(ids.size());
            local.emplace(v, i);
            ids.push_back(v);
            pts.push_back(Vec2{vertices[v].x, vertices[v].y});
            return i;
        };
        const auto& tri = terrain.mesh.triangles[t];
        std::vector<std::uint32_t> boundary;
        for (int e = 0; e < 3; ++e) {
            const std::uint32_t a = tri[e], b = tri[(e + 1) % 3];
            boundary.push_back(a);
            auto it = edge_splits.find(edge_key(a, b));
            if (it == edge_splits.end()) continue;
            if (a < b) for (const auto& s : it->second) boundary.push_back(s.second);
            else for (auto s = it->second.rbegin(); s != it->second.rend(); ++s) boundary.push_back(s->second);
        }
        for (std::size_t i = 0; i < boundary.size(); ++i)
            cons.push_back({local_of(boundary[i]), local_of(boundary[(i + 1) % boundary.size()])});
        for (const std::uint32_t p : ct.points) local_of(p);
        for (const auto& s : ct.segments) cons.push_back({local_of(s[0]), local_of(s[1])});
        const internal::CdtResult cdt = internal::constrained_delaunay(pts, cons);
        if (cdt.added_vertices || cdt.merged_points) {
            std::ostringstream os;
            os << "terrain triangle " << t << " near " << where(pts[0]) << ": CGAL added " << cdt.added_vertices
               << " and merged " << cdt.merged_points << " vertices (buildings";
            for (const auto bi : ct.buildings) os << " " << placed[std::size_t(bi)].id;
            os << ")";
            result.diagnostics.push_back(os.str());
        }
        for (const auto& s : cdt.triangles) {
            if (s.nesting < 1) continue;  // outside the triangle's own boundary
            const Vec2 c{(pts[s.v[0]].x + pts[s.v[1]].x + pts[s.v[2]].x) / 3.0,
                         (pts[s.v[0]].y + pts[s.v[1]].y + pts[s.v[2]].y) / 3.0};
            bool under = false;
            for (const auto bi : ct.buildings) under = under || footprint[std::size_t(bi)].contains(c);
            if (!under) add_tri(ids[s.v[0]], ids[s.v[1]], ids[s.v[2]], SurfaceKind::terrain, -1);
        }
    }
}

}  // namespace umbra::modeling::internal
