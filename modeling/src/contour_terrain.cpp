// Terrain from iso-altitude contours (see slices_terrain.hpp): automated contour closing (thesis Algorithm 4), the
// slice reconstruction between levels, scoring against a grid, and the plain CDT TIN baseline.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <unordered_map>
#include <unordered_set>

#include "internal/cdt.hpp"
#include "umbra/base/error.hpp"
#include "umbra/base/geometry2d.hpp"
#include "umbra/base/union_find.hpp"
#include "umbra/modeling/slices_terrain.hpp"

namespace umbra::modeling {

namespace {

struct Border {
    MapRect r;
    double W, H;
    explicit Border(const MapRect& rect) : r(rect), W(rect.x1 - rect.x0), H(rect.y1 - rect.y0) {}
    double perimeter() const { return 2 * (W + H); }
    double distance(const Vec2& p) const {
        return std::min({std::abs(p.x - r.x0), std::abs(p.x - r.x1), std::abs(p.y - r.y0), std::abs(p.y - r.y1)});
    }
    /// Counter-clockwise perimeter coordinate of a point on the border.
    double s(const Vec2& p) const {
        const double d[4] = {std::abs(p.y - r.y0), std::abs(p.x - r.x1), std::abs(p.y - r.y1), std::abs(p.x - r.x0)};
        const int side = static_cast<int>(std::min_element(d, d + 4) - d);
        switch (side) {
            case 0: return std::clamp(p.x - r.x0, 0.0, W);
            case 1: return W + std::clamp(p.y - r.y0, 0.0, H);
            case 2: return W + H + std::clamp(r.x1 - p.x, 0.0, W);
            default: return std::fmod(2 * W + H + std::clamp(r.y1 - p.y, 0.0, H), perimeter());
        }
    }
    Vec2 corner(int k) const {
        switch (k % 4) {
            case 0: return {r.x0, r.y0};
            case 1: return {r.x1, r.y0};
            case 2: return {r.x1, r.y1};
            default: return {r.x0, r.y1};
        }
    }
    double corner_s(int k) const {
        const double c[4] = {0, W, W + H, 2 * W + H};
        return c[k % 4];
    }
    /// Corners strictly inside the CCW arc from s0 to s1.
    std::vector<Vec2> corners_between(double s0, double s1) const {
        std::vector<Vec2> out;
        const double P = perimeter();
        double len = s1 - s0;
        if (len <= 0) len += P;
        for (int k = 0; k < 8; ++k) {
            double d = corner_s(k) - s0;
            while (d <= 0) d += P;
            if (d < len && (out.empty() || k < 4 || d > 0)) {
                // collect in order of d
            }
        }
        std::vector<std::pair<double, Vec2>> cs;
        for (int k = 0; k < 4; ++k) {
            double d = corner_s(k) - s0;
            while (d <= 1e-12) d += P;
            if (d < len - 1e-12) cs.push_back({d, corner(k)});
        }
        std::sort(cs.begin(), cs.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
        for (const auto& c : cs) out.push_back(c.second);
        return out;
    }
};

}  // namespace

namespace {

/// Joins open lines of one level that share an end (tracers split lines at tile or segment boundaries); a line whose
/// ends meet becomes a ring.
std::vector<IsoLine> join_lines(std::vector<IsoLine> in, double tol, std::size_t& joined) {
    auto same = [&](const Vec2& a, const Vec2& b) { return std::hypot(a.x - b.x, a.y - b.y) <= tol; };
    for (bool changed = true; changed;) {
        changed = false;
        for (std::size_t i = 0; i < in.size() && !changed; ++i) {
            if (in[i].closed) continue;
            for (std::size_t j = 0; j < in.size() && !changed; ++j) {
                if (i == j || in[j].closed || in[j].elevation_m != in[i].elevation_m) continue;
                auto& a = in[i].points;
                auto b = in[j].points;
                if (same(a.back(), b.back())) std::reverse(b.begin(), b.end());
                else if (same(a.front(), b.front())) std::reverse(a.begin(), a.end());
                else if (same(a.front(), b.back())) {
                    std::reverse(a.begin(), a.end());
                    std::reverse(b.begin(), b.end());
                }
                if (!same(a.back(), b.front())) continue;
                a.insert(a.end(), b.begin() + 1, b.end());
                // The shared end often comes with a shared last segment (both lines run to the border along the
                // same grid edge): the join is then a zero-width spike, removed.
                for (bool spike = true; spike;) {
                    spike = false;
                    for (std::size_t k = 1; k + 1 < a.size(); ++k)
                        if (same(a[k - 1], a[k + 1]) || same(a[k - 1], a[k])) {
                            const std::size_t drop = same(a[k - 1], a[k]) ? 1 : 2;
                            a.erase(a.begin() + static_cast<long>(k), a.begin() + static_cast<long>(k + drop));
                            spike = true;
                            break;
                        }
                }
                in[i].id += "+" + in[j].id;
                in.erase(in.begin() + static_cast<long>(j));
                ++joined;
                changed = true;
            }
        }
        for (auto& l : in)
            if (!l.closed && l.points.size() >= 4 && same(l.points.front(), l.points.back())) {
                l.points.pop_back();
                l.closed = true;
            }
    }
    return in;
}

/// Appends the vertices of `l` to `pts` (their level to `level`) and its edges to `cons` as constraints, with the
/// closing edge of a ring; returns the index of its first vertex.
std::uint32_t append_line(const IsoLine& l, std::vector<Vec2>& pts, std::vector<double>& level,
                          std::vector<std::array<std::uint32_t, 2>>& cons) {
    const auto base = static_cast<std::uint32_t>(pts.size());
    const auto n = static_cast<std::uint32_t>(l.points.size());
    for (const auto& p : l.points) {
        pts.push_back(p);
        level.push_back(l.elevation_m);
    }
    for (std::uint32_t k = 0; k + 1 < n; ++k) cons.push_back({base + k, base + k + 1});
    if (l.closed) cons.push_back({base + n - 1, base});
    return base;
}

/// The terrain between consecutive levels (thesis §4.2.2.1 surface): the slab between levels h and h'
/// is tiled over its band, region(h) \ region(h'), by the lifted 2-D constrained Delaunay triangulation of the
/// band (the projection tiling for nested slices; with every level's lines and the map rectangle as constraints,
/// all bands come out of one triangulation, each band face bounded by its own lines only). Terrain does not use
/// the 3-D Boissonnat-Geiger tiling: its tetrahedra, projected, are not a height field (on the volcano 256
/// of 5307 grid nodes lie under two sheets, up to 17 m apart) and they link each contour to the nearest points of
/// the next level rather than to its visible neighbours. The tiling alone is the plain contour TIN's; the slices
/// add what the TIN cannot know:
///  - Flat triangles (all three vertices on one line level) get a Steiner point on the band's skeleton (the
///    triangle's circumcentre, a vertex of the Voronoi diagram of the contour points, when it lies in the
///    triangle, else its centroid), at the height interpolated from its distances to the band's two levels
///    (Thibault & Gold 2000, "Terrain reconstruction from contours by skeleton construction", GeoInformatica 4(4)).
///    Whether the flat patch is a spur going up or a valley going down is not a guess: the closed regions of
///    Algorithm 4 say on which side of its level the patch lies.
///  - A band face bounded by one level only (a summit above the last ring, a depression, the map below the
///    lowest level) is a cap: heights continue the slope of the neighbouring levels (rise = interval × distance
///    to the ring / local spacing of the ring from the next level out), bounded by half an interval, since a
///    further contour would otherwise have been drawn.
///    The skeleton crosses the flat triangle's chords (its edges that are not line edges): they are split at their
///    midpoints, heights alike, and the triangle beside each chord is split with it, so that no flat edge is left
///    for the lift to stop at (on the volcano, the 194 m node beside the 195 m spot height sat on a 190 m chord).
///  - Spot heights (a ring traced around one grid node comes as a single point) are vertices: summits, pits.
///  - The map rectangle's corners and the line ends on it close the triangulation, so the surface covers the
///    whole rectangle (corners take the height of their band like Steiner points).
/// One planar triangulation lifted: a height field and a 2-manifold with the rectangle as its boundary.
struct BandTiling {
    std::vector<Vec3> vertices;
    std::vector<std::array<std::uint32_t, 3>> triangles;
    std::size_t steiner = 0, faces = 0, cap_faces = 0, flat_left = 0, spot_heights = 0;
    std::vector<std::string> notes;
};

BandTiling tile_bands(const std::vector<IsoLine>& lines, const MapRect& rect, const ContourStack& stack,
                      double interval) {
    BandTiling out;
    std::vector<Vec2> pts;
    std::vector<double> level;  // NaN: not on a line (corner, Steiner point)
    std::vector<char> is_spot;  // per point (resized below): a one-point line
    std::vector<std::array<std::uint32_t, 2>> cons;
    struct BorderPoint {
        double s;
        std::uint32_t id;
    };
    const Border border(rect);
    std::vector<BorderPoint> on_border;
    for (const auto& l : lines) {
        if (l.points.size() == 1) {
            // A ring traced around a single node comes as one point: a spot height (a summit or the bottom of a
            // pit at that level), kept as a vertex.
            is_spot.resize(pts.size() + 1, 0);
            is_spot.back() = 1;
            pts.push_back(l.points[0]);
            level.push_back(l.elevation_m);
            ++out.spot_heights;
            continue;
        }
        if (l.points.size() < 2 || (l.closed && l.points.size() < 3)) continue;
        const std::uint32_t base = append_line(l, pts, level, cons);
        const auto n = static_cast<std::uint32_t>(l.points.size());
        if (!l.closed) {
            on_border.push_back({border.s(l.points.front()), base});
            on_border.push_back({border.s(l.points.back()), base + n - 1});
        }
    }
    // The rectangle: its corners and the line ends, joined in perimeter order as constraints. No samples of the
    // border between the line ends: lifted like Steiner points they fit worse than the triangles from the line
    // ends, since the border runs along shelves that a distance ratio lifts (on the volcano, samples 1 to 3 mean
    // contour edge lengths apart give 0.76-0.78 m RMS against 0.73 m).
    for (int k = 0; k < 4; ++k) {
        on_border.push_back({border.corner_s(k), static_cast<std::uint32_t>(pts.size())});
        pts.push_back(border.corner(k));
        level.push_back(std::nan(""));
    }
    std::sort(on_border.begin(), on_border.end(), [](const auto& x, const auto& y) { return x.s < y.s; });
    for (std::size_t i = 0; i < on_border.size(); ++i) {
        const auto next = on_border[(i + 1) % on_border.size()].id;
        if (on_border[i].id != next) cons.push_back({on_border[i].id, next});
    }
    is_spot.resize(pts.size(), 0);
    std::unordered_set<std::uint64_t> constrained;
    auto key = [](std::uint32_t a, std::uint32_t b) {
        return (static_cast<std::uint64_t>(std::min(a, b)) << 32) | std::max(a, b);
    };
    for (const auto& c : cons) constrained.insert(key(c[0], c[1]));
    // Band of a point: the highest level whose region (the closed "above h" rings of Algorithm 4) holds it.
    std::vector<double> slice_z;
    for (const auto& s : stack.slices) slice_z.push_back(s.z);
    auto band_of = [&](const Vec2& p) {
        double h = stack.slices.front().z;  // the base slice: below the lowest level
        for (std::size_t k = 1; k < stack.slices.size(); ++k) {
            Rings rs;
            for (const auto& c : stack.slices[k].contours) rs.push_back(c.points);
            if (point_in_rings(rs, p)) h = stack.slices[k].z;
        }
        return h;
    };
    auto next_level = [&](double h) {
        for (double z : slice_z)
            if (z > h) return z;
        return h + interval;
    };
    std::vector<std::uint32_t> steiner_face;  // per Steiner point: the face it was put in (index into faces)
    internal::CdtResult cdt;
    struct Face {
        double lo = 0, hi = 0;
        bool has_lo = false, has_hi = false;
        std::vector<std::array<std::uint32_t, 2>> lo_edges, hi_edges;
    };
    std::vector<Face> faces;
    std::vector<std::uint32_t> face_of_tri;
    auto build_faces = [&]() {
        const auto& T = cdt.triangles;
        UnionFind parts(T.size());  // triangles joined across unconstrained edges
        std::unordered_map<std::uint64_t, std::uint32_t> edge_tri;
        for (std::uint32_t t = 0; t < T.size(); ++t)
            for (int k = 0; k < 3; ++k) {
                const auto e = key(T[t].v[k], T[t].v[(k + 1) % 3]);
                if (constrained.count(e)) continue;
                const auto it = edge_tri.find(e);
                if (it == edge_tri.end()) edge_tri.emplace(e, t);
                else parts.unite(t, it->second);
            }
        std::unordered_map<std::size_t, std::uint32_t> root_face;  // faces numbered by their first triangle
        face_of_tri.assign(T.size(), 0);
        faces.clear();
        std::vector<double> best_area;
        std::vector<Vec2> sample;
        for (std::uint32_t t = 0; t < T.size(); ++t) {
            const auto r = parts.find(t);
            auto it = root_face.find(r);
            if (it == root_face.end()) {
                it = root_face.emplace(r, static_cast<std::uint32_t>(faces.size())).first;
                faces.emplace_back();
                best_area.push_back(-1);
                sample.emplace_back();
            }
            const std::uint32_t f = it->second;
            face_of_tri[t] = f;
            const Vec2 &a = pts[T[t].v[0]], &b = pts[T[t].v[1]], &c = pts[T[t].v[2]];
            const double area = std::abs(orient(a, b, c));
            if (area > best_area[f]) {
                best_area[f] = area;
                sample[f] = {(a.x + b.x + c.x) / 3, (a.y + b.y + c.y) / 3};
            }
        }
        for (std::size_t f = 0; f < faces.size(); ++f) {
            faces[f].lo = band_of(sample[f]);
            faces[f].hi = next_level(faces[f].lo);
        }
        // Boundary edges of each face, by level; a spot height in a face counts as an edge of no length of its
        // level (the summit above the last ring is then a band between the ring and the spot).
        std::unordered_set<std::uint32_t> spot_seen;
        for (std::uint32_t t = 0; t < T.size(); ++t) {
            auto& F = faces[face_of_tri[t]];
            for (auto v : T[t].v) {
                if (!is_spot[v] || !spot_seen.insert(v).second) continue;
                if (level[v] == F.lo) {
                    F.lo_edges.push_back({v, v});
                    F.has_lo = true;
                } else if (level[v] == F.hi) {
                    F.hi_edges.push_back({v, v});
                    F.has_hi = true;
                }
            }
            for (int k = 0; k < 3; ++k) {
                const std::uint32_t a = T[t].v[k], b = T[t].v[(k + 1) % 3];
                if (!constrained.count(key(a, b)) || std::isnan(level[a]) || level[a] != level[b]) continue;
                if (level[a] == F.lo) {
                    F.lo_edges.push_back({a, b});
                    F.has_lo = true;
                } else if (level[a] == F.hi) {
                    F.hi_edges.push_back({a, b});
                    F.has_hi = true;
                }
            }
        }
    };
    cdt = internal::constrained_delaunay(pts, cons);
    // Lines of different levels never cross in a contour map; crossing ones make CGAL add vertices, and the
    // triangles at them are left out (holes in the surface): said, not hidden.
    if (cdt.added_vertices)
        out.notes.push_back("surface: " + std::to_string(cdt.added_vertices) +
                            " crossing(s) of lines or of a line and the rectangle; the triangles there are missing");
    if (cdt.merged_points)
        out.notes.push_back("surface: " + std::to_string(cdt.merged_points) + " duplicate point(s) merged");
    build_faces();
    // Steiner points in the flat triangles.
    const std::size_t first_steiner = pts.size();
    std::vector<std::int64_t> steiner_of_tri(cdt.triangles.size(), -1);
    for (std::uint32_t t = 0; t < cdt.triangles.size(); ++t) {
        const auto& v = cdt.triangles[t].v;
        if (std::isnan(level[v[0]]) || level[v[0]] != level[v[1]] || level[v[1]] != level[v[2]]) continue;
        const Vec2 &a = pts[v[0]], &b = pts[v[1]], &c = pts[v[2]];
        const double d = 2 * orient(a, b, c);
        if (std::abs(d) < 1e-12) continue;
        Vec2 p{(a.x + b.x + c.x) / 3, (a.y + b.y + c.y) / 3};
        const double a2 = a.x * a.x + a.y * a.y, b2 = b.x * b.x + b.y * b.y, c2 = c.x * c.x + c.y * c.y;
        const Vec2 cc{(a2 * (b.y - c.y) + b2 * (c.y - a.y) + c2 * (a.y - b.y)) / d,
                      (a2 * (c.x - b.x) + b2 * (a.x - c.x) + c2 * (b.x - a.x)) / d};
        // Inside the triangle by a margin (a circumcentre on an edge would make slivers).
        const double m = 0.05 * std::abs(d) / 2;
        if (orient(a, b, cc) * (d > 0 ? 1 : -1) > m && orient(b, c, cc) * (d > 0 ? 1 : -1) > m &&
            orient(c, a, cc) * (d > 0 ? 1 : -1) > m)
            p = cc;
        steiner_of_tri[t] = static_cast<std::int64_t>(pts.size());
        pts.push_back(p);
        level.push_back(std::nan(""));
        steiner_face.push_back(face_of_tri[t]);
        ++out.steiner;
    }
    // The skeleton crosses the chords of the flat triangles (edges between two vertices of one level that are not
    // line edges): each such chord is split at its midpoint, so that the lift reaches the triangle beside it.
    std::unordered_map<std::uint64_t, std::uint32_t> chord_mid;
    for (std::uint32_t t = 0; t < cdt.triangles.size(); ++t) {
        if (steiner_of_tri[t] < 0) continue;
        const auto& v = cdt.triangles[t].v;
        for (int k = 0; k < 3; ++k) {
            const std::uint32_t a = v[k], b = v[(k + 1) % 3];
            if (std::isnan(level[a]) || level[a] != level[b] || constrained.count(key(a, b)) ||
                chord_mid.count(key(a, b)))
                continue;
            chord_mid.emplace(key(a, b), static_cast<std::uint32_t>(pts.size()));
            pts.push_back({(pts[a].x + pts[b].x) / 2, (pts[a].y + pts[b].y) / 2});
            level.push_back(std::nan(""));
            steiner_face.push_back(face_of_tri[t]);
            ++out.steiner;
        }
    }
    // Heights of the points off the lines, from the face they lie in (of the first triangulation: Steiner points
    // are free points inside a face, so faces do not change).
    std::vector<std::int64_t> vertex_face(pts.size(), -1);
    for (std::uint32_t t = 0; t < cdt.triangles.size(); ++t)
        for (auto v : cdt.triangles[t].v)
            if (std::isnan(level[v])) vertex_face[v] = face_of_tri[t];
    for (std::size_t i = first_steiner; i < pts.size(); ++i) vertex_face[i] = steiner_face[i - first_steiner];
    auto edge_distance = [&](const Vec2& p, const std::vector<std::array<std::uint32_t, 2>>& edges) {
        double d = 1e300;
        for (const auto& e : edges) d = std::min(d, point_segment_distance(p, pts[e[0]], pts[e[1]]));
        return d;
    };
    // Local spacing of a cap's ring from the next level out: the mean distance of the ring's vertices to the
    // nearest vertex of that level (the slope the cap continues).
    std::map<double, std::vector<std::uint32_t>> at_level;
    for (std::uint32_t i = 0; i < first_steiner; ++i)
        if (!std::isnan(level[i])) at_level[level[i]].push_back(i);
    auto ring_spacing = [&](const std::vector<std::array<std::uint32_t, 2>>& ring, double other) {
        double sum = 0;
        std::size_t n = 0;
        const auto it = at_level.find(other);
        if (it == at_level.end()) return 0.0;
        for (const auto& e : ring) {
            double d = 1e300;
            for (auto i : it->second) d = std::min(d, std::hypot(pts[i].x - pts[e[0]].x, pts[i].y - pts[e[0]].y));
            if (d < 1e300) {
                sum += d;
                ++n;
            }
        }
        return n ? sum / n : 0.0;
    };
    std::vector<double> spacing(faces.size(), -1);
    auto prev_level = [&](double h) {
        double p = h - interval;
        for (double z : slice_z)
            if (z < h) p = z;
        return p;
    };
    std::vector<double> z(pts.size(), 0);
    for (std::size_t i = 0; i < pts.size(); ++i) {
        if (!std::isnan(level[i])) {
            z[i] = level[i];
            continue;
        }
        if (vertex_face[i] < 0) {  // not in any triangle (a duplicate point): any height, unused
            z[i] = stack.slices.front().z;
            continue;
        }
        const auto f = static_cast<std::size_t>(vertex_face[i]);
        const Face& F = faces[f];
        const double dz = F.hi - F.lo;
        if (F.has_lo && F.has_hi) {
            const double dl = edge_distance(pts[i], F.lo_edges), dh = edge_distance(pts[i], F.hi_edges);
            z[i] = F.lo + dz * (dl + dh > 0 ? dl / (dl + dh) : 0.5);
        } else if (F.has_lo || F.has_hi) {
            const bool up = F.has_lo;  // a summit over its last ring, else a depression (or the map's lowest part)
            const auto& ring = up ? F.lo_edges : F.hi_edges;
            if (spacing[f] < 0) spacing[f] = ring_spacing(ring, up ? prev_level(F.lo) : next_level(F.hi));
            const double d = edge_distance(pts[i], ring);
            const double rise = spacing[f] > 0 ? std::min(dz * d / spacing[f], 0.5 * dz) : 0.5 * dz;
            z[i] = up ? F.lo + rise : F.hi - rise;
        } else {
            z[i] = F.lo + 0.5 * dz;
        }
    }
    for (const auto& F : faces) out.cap_faces += (F.has_lo != F.has_hi);
    out.faces = faces.size();
    for (std::size_t i = 0; i < pts.size(); ++i) out.vertices.push_back({pts[i].x, pts[i].y, z[i]});
    // Each flat triangle becomes a star around its Steiner point; the sloped triangles stay as they are (a
    // Delaunay re-insertion would also re-cut sloped neighbours, whose linear fit between two levels is good).
    for (std::uint32_t t = 0; t < cdt.triangles.size(); ++t) {
        const auto& v = cdt.triangles[t].v;
        const Vec2 &a = pts[v[0]], &b = pts[v[1]], &c = pts[v[2]];
        if (orient(a, b, c) <= 0) continue;  // no area (a sliver along a nudged border end)
        const std::int64_t s = steiner_of_tri[t];
        // The triangle's boundary with the chord midpoints in it.
        std::uint32_t ring[6];
        int n = 0, mids = 0, mid_at = -1;
        for (int k = 0; k < 3; ++k) {
            ring[n++] = v[k];
            const auto it = chord_mid.find(key(v[k], v[(k + 1) % 3]));
            if (it != chord_mid.end()) {
                if (mids++ == 0) mid_at = n;
                ring[n++] = it->second;
            }
        }
        if (s >= 0) {  // a star around the Steiner point (inside the triangle: the fan is valid)
            for (int k = 0; k < n; ++k)
                out.triangles.push_back({ring[k], ring[(k + 1) % n], static_cast<std::uint32_t>(s)});
            continue;
        }
        if (mids == 0) {
            out.triangles.push_back(v);
            out.flat_left += z[v[0]] == z[v[1]] && z[v[1]] == z[v[2]];
            continue;
        }
        if (mids == 1) {  // two triangles from the midpoint to the opposite vertex
            const std::uint32_t m = ring[mid_at], p = ring[(mid_at + 1) % 4], o = ring[(mid_at + 2) % 4],
                                q = ring[(mid_at + 3) % 4];
            out.triangles.push_back({m, p, o});
            out.triangles.push_back({o, q, m});
            continue;
        }
        // Two or three midpoints: cut off the corners at the midpoints, then the middle (a triangle or a convex
        // trapezoid, split along a diagonal).
        bool is_mid[6] = {};
        for (int k = 0; k < n; ++k) is_mid[k] = std::isnan(level[ring[k]]) && ring[k] >= first_steiner;
        std::vector<std::uint32_t> middle;
        for (int k = 0; k < n; ++k) {
            if (!is_mid[k] && is_mid[(k + n - 1) % n] && is_mid[(k + 1) % n]) {
                out.triangles.push_back({ring[(k + n - 1) % n], ring[k], ring[(k + 1) % n]});
                continue;
            }
            middle.push_back(ring[k]);
        }
        for (std::size_t k = 1; k + 1 < middle.size(); ++k)
            out.triangles.push_back({middle[0], middle[k], middle[k + 1]});
    }
    return out;
}

}  // namespace

ContourTerrain terrain_from_contours(const std::vector<IsoLine>& input, const ContourTerrainOptions& options) {
    if (input.empty()) throw InputError("contours", "no iso-line");
    std::size_t joined = 0;
    std::vector<IsoLine> lines = join_lines(input, std::max(options.border_tolerance_m, 1e-9), joined);
    MapRect rect = options.rect;
    if (!(rect.x1 > rect.x0 && rect.y1 > rect.y0)) {
        rect = {1e300, 1e300, -1e300, -1e300};
        for (const auto& l : lines)
            for (const auto& p : l.points) {
                rect.x0 = std::min(rect.x0, p.x); rect.y0 = std::min(rect.y0, p.y);
                rect.x1 = std::max(rect.x1, p.x); rect.y1 = std::max(rect.y1, p.y);
            }
    }
    const Border border(rect);
    const double tol = std::max(options.border_tolerance_m, 1e-9 * (border.W + border.H));
    std::map<double, std::vector<std::size_t>> levels;
    for (std::size_t i = 0; i < lines.size(); ++i) {
        const auto& l = lines[i];
        if (!l.closed)
            for (const Vec2& e : {l.points.front(), l.points.back()})
                if (border.distance(e) > tol)
                    throw InputError("line " + l.id,
                                     "open line at " + std::to_string(l.elevation_m) + " m ends at (" +
                                         std::to_string(e.x) + ", " + std::to_string(e.y) +
                                         "), off the map rectangle; expected ends on the rectangle or a closed ring");
        levels[l.elevation_m].push_back(i);
    }
    if (levels.size() < 2) throw InputError("contours", "fewer than 2 levels");
    // Lines of one level that end at the same border point (a tracer splits a line where it touches the map edge):
    // each end moves 1e-6 of the perimeter along the border towards its own line, so that the closed regions stay
    // simple polygons (the pinch becomes a tiny gap or a tiny border piece).
    std::size_t nudged = 0;
    for (const auto& [h, ids] : levels) {
        std::vector<std::pair<std::size_t, bool>> ends;
        for (auto i : ids)
            if (!lines[i].closed && lines[i].points.size() >= 2) {
                ends.push_back({i, true});
                ends.push_back({i, false});
            }
        auto endpoint = [&](const std::pair<std::size_t, bool>& e) -> Vec2& {
            return e.second ? lines[e.first].points.front() : lines[e.first].points.back();
        };
        // The first vertex of the line, from that end, off the end's normal line: the side the line leaves to.
        auto neighbour = [&](const std::pair<std::size_t, bool>& e, const double* t) {
            const auto& p = lines[e.first].points;
            const Vec2 q = e.second ? p.front() : p.back();
            for (std::size_t k = 1; k < p.size(); ++k) {
                const Vec2 n = e.second ? p[k] : p[p.size() - 1 - k];
                if (std::abs((n.x - q.x) * t[0] + (n.y - q.y) * t[1]) > tol) return n;
            }
            return q;
        };
        for (std::size_t a = 0; a < ends.size(); ++a)
            for (std::size_t b = a + 1; b < ends.size(); ++b) {
                Vec2& pa = endpoint(ends[a]);
                Vec2& pb = endpoint(ends[b]);
                if (std::hypot(pa.x - pb.x, pa.y - pb.y) > tol) continue;
                const double eps = 1e-6 * border.perimeter();
                for (auto e : {ends[a], ends[b]}) {
                    Vec2& q = endpoint(e);
                    const double sq = border.s(q);
                    const double t[4][2] = {{1, 0}, {0, 1}, {-1, 0}, {0, -1}};
                    const int side = sq < border.W                ? 0
                                     : sq < border.W + border.H     ? 1
                                     : sq < 2 * border.W + border.H ? 2
                                                                    : 3;
                    const Vec2 n = neighbour(e, t[side]);
                    const double dir = (n.x - q.x) * t[side][0] + (n.y - q.y) * t[side][1] > 0 ? 1 : -1;
                    q.x += dir * eps * t[side][0];
                    q.y += dir * eps * t[side][1];
                }
                ++nudged;
            }
    }
    double interval = 1e300;
    for (auto it = std::next(levels.begin()); it != levels.end(); ++it)
        interval = std::min(interval, it->first - std::prev(it)->first);

    ContourTerrain out;
    out.rect = rect;
    if (joined) out.closing_notes.push_back(std::to_string(joined) + " line(s) joined to a neighbour at a shared end");
    if (nudged)
        out.closing_notes.push_back(std::to_string(nudged) + " pair(s) of line ends on one border point moved apart");
    out.stack.name = "terrain";
    out.stack.source = "contours";
    // Evidence points: interior vertices of every line, with their level.
    std::vector<std::pair<Vec2, double>> evidence;
    for (const auto& l : lines)
        for (std::size_t k = 0; k < l.points.size() && l.points.size() > 1; ++k)
            if (border.distance(l.points[k]) > 10 * tol) evidence.push_back({l.points[k], l.elevation_m});
    // Closed rings: summit unless the smallest enclosing ring of another level is higher.
    auto ring_is_depression = [&](const IsoLine& ring) {
        double best_area = 1e300, best_level = 0;
        bool found = false;
        for (const auto& o : lines) {
            if (!o.closed || o.points.size() < 3 || o.elevation_m == ring.elevation_m) continue;
            if (!point_in_ring(o.points, ring.points[0])) continue;
            const double a = std::abs(modeling::signed_area(o.points));
            if (a < best_area) { best_area = a; best_level = o.elevation_m; found = true; }
        }
        return found && best_level > ring.elevation_m;
    };

    Slice base{levels.begin()->first - interval, {}};
    base.contours.push_back({{{rect.x0, rect.y0}, {rect.x1, rect.y0}, {rect.x1, rect.y1}, {rect.x0, rect.y1}}, "map"});
    out.stack.slices.push_back(base);
    for (const auto& [h, ids] : levels) {
        struct End {
            double s;
            std::size_t line;
            bool start;
        };
        std::vector<End> ends;
        Rings closed_rings;
        std::vector<std::string> closed_ids;
        std::size_t depressions = 0;
        for (auto i : ids) {
            const auto& l = lines[i];
            if (l.closed && l.points.size() < 3) {
                out.closing_notes.push_back("line " + l.id + " at " + std::to_string(h) +
                                            " m is a point (a spot height): a vertex of the surface only");
                continue;
            }
            if (l.closed) {
                closed_rings.push_back(l.points);
                closed_ids.push_back(l.id);
                depressions += ring_is_depression(l);
                continue;
            }
            ends.push_back({border.s(l.points.front()), i, true});
            ends.push_back({border.s(l.points.back()), i, false});
        }
        std::sort(ends.begin(), ends.end(), [](const End& a, const End& b) { return a.s < b.s; });
        const std::size_t n = ends.size();
        auto chains = [&](int parity) {
            Rings rings;
            std::vector<char> used(n, 0);
            for (std::size_t k0 = 0; k0 < n; ++k0) {
                if (static_cast<int>(k0 % 2) != parity || used[k0]) continue;
                std::vector<Vec2> ring;
                std::size_t k = k0;
                for (std::size_t guard = 0; guard <= n && !used[k]; ++guard) {
                    used[k] = 1;
                    const std::size_t k1 = (k + 1) % n;
                    for (const auto& c : border.corners_between(ends[k].s, ends[k1].s)) ring.push_back(c);
                    // Follow the line from end k1 to its other end.
                    const auto& l = lines[ends[k1].line];
                    if (ends[k1].start) ring.insert(ring.end(), l.points.begin(), l.points.end());
                    else ring.insert(ring.end(), l.points.rbegin(), l.points.rend());
                    std::size_t other = 0;
                    for (std::size_t m = 0; m < n; ++m)
                        if (ends[m].line == ends[k1].line && m != k1) other = m;
                    k = other;
                }
                if (ring.size() >= 3) rings.push_back(std::move(ring));
            }
            return rings;
        };
        Slice slice{h, {}};
        std::string note = "level " + std::to_string(h) + " m: " + std::to_string(n / 2) + " open line(s), " +
                           std::to_string(closed_rings.size()) + " ring(s) (" + std::to_string(depressions) +
                           " depression(s))";
        Rings chosen;
        if (n > 0) {
            Rings cand[2] = {chains(0), chains(1)};
            long score[2] = {0, 0};
            double area[2] = {0, 0};
            for (int p = 0; p < 2; ++p) {
                Rings all = cand[p];
                all.insert(all.end(), closed_rings.begin(), closed_rings.end());
                for (const auto& r : cand[p]) area[p] += std::abs(modeling::signed_area(r));
                for (const auto& [q, level] : evidence) {
                    if (level == h) continue;
                    const bool in = point_in_rings(all, q);
                    score[p] += (level > h) == in ? 1 : -1;
                }
            }
            int pick = score[1] > score[0] ? 1 : 0;
            if (score[0] == score[1]) {
                pick = area[1] < area[0] ? 1 : 0;
                ++out.ambiguous_levels;
                note += "; AMBIGUOUS (equal evidence " + std::to_string(score[0]) + "): took the smaller region";
            } else {
                note += "; closed on the side with evidence " + std::to_string(std::max(score[0], score[1])) +
                        " vs " + std::to_string(std::min(score[0], score[1]));
            }
            chosen = cand[pick];
        }
        std::size_t c = 0;
        for (auto& r : chosen)
            slice.contours.push_back({std::move(r), "h" + std::to_string(h) + "_chain" + std::to_string(c++)});
        for (std::size_t k = 0; k < closed_rings.size(); ++k)
            slice.contours.push_back({closed_rings[k], "h" + std::to_string(h) + "_ring" + closed_ids[k]});
        out.closing_notes.push_back(note);
        if (!slice.contours.empty()) out.stack.slices.push_back(std::move(slice));
    }
    // The terrain surface: each slab tiled over its band (tile_bands, above).
    const BandTiling tiling = tile_bands(lines, rect, out.stack, interval);
    out.tiling = {tiling.faces, tiling.cap_faces, tiling.steiner, tiling.spot_heights, tiling.flat_left};
    out.closing_notes.insert(out.closing_notes.end(), tiling.notes.begin(), tiling.notes.end());
    // The closed solid of the stack (the slice reconstruction's report: mapping groups, handles, checks).
    ContourStack stack = out.stack;
    auto rec = reconstruct_surface(stack, {});
    out.report = rec.report;
    out.stack = stack;
    auto& m = out.surface;
    m.vertices = tiling.vertices;
    m.triangles = tiling.triangles;
    m.kind.assign(m.triangles.size(), SurfaceKind::terrain);
    m.building.assign(m.triangles.size(), -1);
    return out;
}

namespace {

/// Running sums of a HeightScore: every added error counts a node and updates the maximum |error|; finish() sets
/// the RMS and the mean.
struct ErrorSums {
    double sum = 0, sum2 = 0;
    void add(HeightScore& score, double e) {
        ++score.nodes;
        sum += e;
        sum2 += e * e;
        score.max_m = std::max(score.max_m, std::abs(e));
    }
    void finish(HeightScore& score) const {
        if (!score.nodes) return;
        score.rms_m = std::sqrt(sum2 / score.nodes);
        score.mean_m = sum / score.nodes;
    }
};

}  // namespace

HeightScore score_against_grid(const TriangleMesh& s, const geo::ElevationGrid& g) {
    // Buckets over the triangles' footprints.
    double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
    for (const auto& v : s.vertices) {
        x0 = std::min(x0, v.x); y0 = std::min(y0, v.y);
        x1 = std::max(x1, v.x); y1 = std::max(y1, v.y);
    }
    const int nb = 128;
    const double bx = (x1 - x0) / nb + 1e-12, by = (y1 - y0) / nb + 1e-12;
    std::vector<std::vector<std::uint32_t>> buckets(nb * nb);
    auto cl = [&](double v) { return std::clamp(static_cast<int>(v), 0, nb - 1); };
    for (std::uint32_t t = 0; t < s.triangles.size(); ++t) {
        const auto& tri = s.triangles[t];
        double tx0 = 1e300, ty0 = 1e300, tx1 = -1e300, ty1 = -1e300;
        for (auto v : tri) {
            tx0 = std::min(tx0, s.vertices[v].x); ty0 = std::min(ty0, s.vertices[v].y);
            tx1 = std::max(tx1, s.vertices[v].x); ty1 = std::max(ty1, s.vertices[v].y);
        }
        for (int j = cl((ty0 - y0) / by); j <= cl((ty1 - y0) / by); ++j)
            for (int i = cl((tx0 - x0) / bx); i <= cl((tx1 - x0) / bx); ++i) buckets[j * nb + i].push_back(t);
    }
    HeightScore sc;
    sc.error_m.assign(static_cast<std::size_t>(g.rows) * g.cols, std::nan(""));
    ErrorSums sums;
    for (int r = 0; r < g.rows; ++r)
        for (int c = 0; c < g.cols; ++c) {
            if (!g.is_valid(c, r)) continue;
            const Vec2 p{g.node_x(c), g.node_y(r)};
            bool hit = false;
            double z = -1e300;
            if (p.x >= x0 && p.x <= x1 && p.y >= y0 && p.y <= y1)
                for (auto t : buckets[cl((p.y - y0) / by) * nb + cl((p.x - x0) / bx)]) {
                    const Vec3 &a = s.vertices[s.triangles[t][0]], &b = s.vertices[s.triangles[t][1]],
                               &d = s.vertices[s.triangles[t][2]];
                    const double det = (b.x - a.x) * (d.y - a.y) - (b.y - a.y) * (d.x - a.x);
                    if (std::abs(det) < 1e-12) continue;
                    const double u = ((p.x - a.x) * (d.y - a.y) - (p.y - a.y) * (d.x - a.x)) / det;
                    const double v = ((b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x)) / det;
                    if (u < -1e-9 || v < -1e-9 || u + v > 1 + 1e-9) continue;
                    z = std::max(z, a.z + u * (b.z - a.z) + v * (d.z - a.z));
                    hit = true;
                }
            if (!hit) {
                ++sc.missed;
                continue;
            }
            const double e = z - g.height_m[g.index(c, r)];
            sc.error_m[g.index(c, r)] = e;
            sums.add(sc, e);
        }
    sums.finish(sc);
    return sc;
}

HeightScore common_nodes(const HeightScore& a, const HeightScore& b) {
    HeightScore o;
    ErrorSums sums;
    for (std::size_t i = 0; i < a.error_m.size() && i < b.error_m.size(); ++i) {
        if (std::isnan(a.error_m[i]) || std::isnan(b.error_m[i])) {
            ++o.missed;
            continue;
        }
        sums.add(o, a.error_m[i]);
    }
    sums.finish(o);
    return o;
}

TriangleMesh contour_tin(const std::vector<IsoLine>& lines) {
    std::vector<Vec2> pts;
    std::vector<double> z;
    std::vector<std::array<std::uint32_t, 2>> cons;
    for (const auto& l : lines) append_line(l, pts, z, cons);
    const auto cdt = internal::constrained_delaunay(pts, cons);
    TriangleMesh m;
    for (std::size_t i = 0; i < pts.size(); ++i) m.vertices.push_back({pts[i].x, pts[i].y, z[i]});
    for (const auto& t : cdt.triangles) m.triangles.push_back(t.v);
    m.kind.assign(m.triangles.size(), SurfaceKind::terrain);
    m.building.assign(m.triangles.size(), -1);
    return m;
}

std::vector<IsoLine> iso_lines_from(const geo::ContourLines& lines) { return lines.lines; }

geo::ElevationGrid grid_from_surface(const TriangleMesh& surface, const MapRect& rect, double cell_m) {
    if (!(cell_m > 0) || !(rect.x1 > rect.x0 && rect.y1 > rect.y0))
        throw InputError("grid_from_surface", "cell_m = " + std::to_string(cell_m) +
                                                  " and the map rectangle must be > 0 and non-empty");
    geo::ElevationGrid g;
    // Cells tile the rectangle exactly: the spacing is rounded to a whole number of cells per side.
    g.cols = std::max(1, static_cast<int>(std::lround((rect.x1 - rect.x0) / cell_m)));
    g.rows = std::max(1, static_cast<int>(std::lround((rect.y1 - rect.y0) / cell_m)));
    if (static_cast<double>(g.cols) * g.rows > 1e8)
        throw InputError("grid_from_surface", "cell_m = " + std::to_string(cell_m) + " gives " +
                                                  std::to_string(g.cols) + " x " + std::to_string(g.rows) +
                                                  " nodes; expected at most 1e8");
    g.cell_dx = (rect.x1 - rect.x0) / g.cols;
    g.cell_dy = (rect.y1 - rect.y0) / g.rows;
    g.origin_x = rect.x0;
    g.origin_y = rect.y1;
    g.height_m.assign(static_cast<std::size_t>(g.cols) * g.rows, 0.0);
    g.valid.assign(g.height_m.size(), 1);
    // Sample the top-most surface at the nodes: its error against a zero grid is its height.
    const HeightScore s = score_against_grid(surface, g);
    for (std::size_t i = 0; i < g.height_m.size(); ++i) {
        if (std::isnan(s.error_m[i])) {
            g.valid[i] = 0;
            g.height_m[i] = std::nan("");
        } else {
            g.height_m[i] = s.error_m[i];
        }
    }
    return g;
}

}  // namespace umbra::modeling
