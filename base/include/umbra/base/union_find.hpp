// Disjoint sets over 0..n−1 (path halving). The root of a set is always its smallest member, so component ids
// derived from roots do not depend on the order in which pairs are united.
#pragma once
#include <cstddef>
#include <numeric>
#include <vector>

namespace umbra {

class UnionFind {
public:
    explicit UnionFind(std::size_t n) : m_parent(n) { std::iota(m_parent.begin(), m_parent.end(), std::size_t(0)); }

    std::size_t size() const { return m_parent.size(); }

    /// The smallest member of x's set.
    std::size_t find(std::size_t x) {
        while (m_parent[x] != x) x = m_parent[x] = m_parent[m_parent[x]];
        return x;
    }

    /// Joins the sets of a and b; returns false when they were already one set.
    bool unite(std::size_t a, std::size_t b) {
        a = find(a), b = find(b);
        if (a == b) return false;
        if (a < b) m_parent[b] = a;
        else m_parent[a] = b;
        return true;
    }

private:
    std::vector<std::size_t> m_parent;
};

}  // namespace umbra
