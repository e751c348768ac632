// Union of touching/overlapping building footprints, their roof cells and overlaps (CGAL Boolean set operations on
// the exact kernel). Kept apart from cdt.cpp: it is the expensive translation unit to compile.
#include <CGAL/Boolean_set_operations_2.h>
#include <CGAL/Exact_predicates_exact_constructions_kernel.h>
#include <CGAL/Polygon_2.h>
#include <CGAL/Polygon_set_2.h>
#include <CGAL/Polygon_with_holes_2.h>

#include <algorithm>
#include <exception>
#include <functional>
#include <iterator>

#include "internal/cdt.hpp"

namespace umbra::modeling::internal {
namespace {

using K = CGAL::Exact_predicates_exact_constructions_kernel;
using Polygon = CGAL::Polygon_2<K>;
using PolygonWithHoles = CGAL::Polygon_with_holes_2<K>;
using PolygonSet = CGAL::Polygon_set_2<K>;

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

// Outer ring CCW, holes CW, as CGAL's Boolean operations require.
PolygonWithHoles to_cgal_pwh(const PolygonRings& rings) {
    Polygon outer = to_cgal(rings.at(0));
    if (outer.is_clockwise_oriented()) outer.reverse_orientation();
    std::vector<Polygon> holes;
    for (std::size_t h = 1; h < rings.size(); ++h) {
        holes.push_back(to_cgal(rings[h]));
        if (holes.back().is_counterclockwise_oriented()) holes.back().reverse_orientation();
    }
    return PolygonWithHoles(outer, holes.begin(), holes.end());
}

PolygonRings from_cgal_pwh(const PolygonWithHoles& pwh) {
    PolygonRings rings{from_cgal(pwh.outer_boundary())};
    for (auto h = pwh.holes_begin(); h != pwh.holes_end(); ++h) rings.push_back(from_cgal(*h));
    return rings;
}

}  // namespace

bool roof_cells(const PolygonRings& block, const std::vector<PolygonRings>& members, const std::vector<double>& heights,
                std::vector<RoofCellRings>& cells, std::string& error) {
    cells.clear();
    try {
        std::vector<double> levels(heights);
        std::sort(levels.begin(), levels.end(), std::greater<double>());
        levels.erase(std::unique(levels.begin(), levels.end()), levels.end());
        const PolygonSet whole(to_cgal_pwh(block));
        PolygonSet taller;  // block ∩ members taller than the current level
        for (std::size_t l = 0; l < levels.size(); ++l) {
            PolygonSet cell;
            if (l + 1 == levels.size()) {
                cell = whole;
            } else {
                for (std::size_t m = 0; m < members.size(); ++m)
                    if (heights[m] == levels[l]) cell.join(to_cgal_pwh(members[m]));
                cell.intersection(whole);
            }
            cell.difference(taller);
            taller.join(cell);
            std::vector<PolygonWithHoles> parts;
            cell.polygons_with_holes(std::back_inserter(parts));
            for (const auto& pwh : parts) {
                if (pwh.is_unbounded()) {
                    error = "a roof cell is unbounded";
                    return false;
                }
                cells.push_back(RoofCellRings{from_cgal_pwh(pwh), levels[l]});
            }
        }
    } catch (const std::exception& e) {
        error = e.what();
        return false;
    }
    return true;
}

bool polygon_intersection_area(const PolygonRings& a, const PolygonRings& b, double& area_m2, std::string& error) {
    area_m2 = 0;
    try {
        std::vector<PolygonWithHoles> out;
        CGAL::intersection(to_cgal_pwh(a), to_cgal_pwh(b), std::back_inserter(out));
        K::FT area = 0;
        for (const auto& pwh : out) {
            area += pwh.outer_boundary().area();
            for (auto h = pwh.holes_begin(); h != pwh.holes_end(); ++h) area += h->area();  // CW: negative
        }
        area_m2 = CGAL::to_double(area);
    } catch (const std::exception& e) {
        error = e.what();
        return false;
    }
    return true;
}

bool polygon_union(const std::vector<PolygonRings>& polygons, std::vector<PolygonRings>& result, std::string& error) {
    result.clear();
    try {
        std::vector<PolygonWithHoles> in;
        in.reserve(polygons.size());
        for (const auto& rings : polygons) in.push_back(to_cgal_pwh(rings));
        std::vector<PolygonWithHoles> out;
        CGAL::join(in.begin(), in.end(), std::back_inserter(out));
        for (const auto& pwh : out) {
            if (pwh.is_unbounded()) {
                error = "union is unbounded";
                return false;
            }
            result.push_back(from_cgal_pwh(pwh));
        }
    } catch (const std::exception& e) {
        error = e.what();
        return false;
    }
    return true;
}

}  // namespace umbra::modeling::internal
