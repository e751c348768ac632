// Union of touching/overlapping building footprints (CGAL Boolean set operations on the exact kernel). Kept apart from
// cdt.cpp: it is the expensive translation unit to compile.
#include <CGAL/Boolean_set_operations_2.h>
#include <CGAL/Exact_predicates_exact_constructions_kernel.h>
#include <CGAL/Polygon_2.h>
#include <CGAL/Polygon_with_holes_2.h>

#include <exception>
#include <iterator>

#include "internal/cdt.hpp"

namespace umbra::modeling::internal {
namespace {

using K = CGAL::Exact_predicates_exact_constructions_kernel;
using Polygon = CGAL::Polygon_2<K>;
using PolygonWithHoles = CGAL::Polygon_with_holes_2<K>;

Polygon to_cgal(const std::vector<Vec2>& ring) {
    Polygon p;
    for (const auto& v : ring) p.push_back(K::Point_2(v.x, v.y));
    return p;
}

std::vector<Vec2> from_cgal(const Polygon& p) {
    std::vector<Vec2> ring;
    ring.reserve(p.size());
    for (auto v = p.vertices_begin(); v != p.vertices_end(); ++v)
        ring.push_back(Vec2{CGAL::to_double(v->x()), CGAL::to_double(v->y())});
    return ring;
}

}  // namespace

bool polygon_union(const std::vector<PolygonRings>& polygons, std::vector<PolygonRings>& result, std::string& error) {
    result.clear();
    try {
        std::vector<PolygonWithHoles> in;
        in.reserve(polygons.size());
        for (const auto& rings : polygons) {
            Polygon outer = to_cgal(rings.at(0));
            if (outer.is_clockwise_oriented()) outer.reverse_orientation();
            std::vector<Polygon> holes;
            for (std::size_t h = 1; h < rings.size(); ++h) {
                holes.push_back(to_cgal(rings[h]));
                if (holes.back().is_counterclockwise_oriented()) holes.back().reverse_orientation();
            }
            in.emplace_back(outer, holes.begin(), holes.end());
        }
        std::vector<PolygonWithHoles> out;
        CGAL::join(in.begin(), in.end(), std::back_inserter(out));
        for (const auto& pwh : out) {
            if (pwh.is_unbounded()) {
                error = "union is unbounded";
                return false;
            }
            PolygonRings rings{from_cgal(pwh.outer_boundary())};
            for (auto h = pwh.holes_begin(); h != pwh.holes_end(); ++h) rings.push_back(from_cgal(*h));
            result.push_back(std::move(rings));
        }
    } catch (const std::exception& e) {
        error = e.what();
        return false;
    }
    return true;
}

}  // namespace umbra::modeling::internal
