// Raw little-endian bytes of work unit files (work_units.cpp: coverage units; distributed_study.cpp: study units).
// The files are written and read by the same build on the same machine kind (their header names the byte order and
// the format), so values travel as their in-memory bytes. Private to umbra_scenarios.
#pragma once
#include <complex>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <type_traits>

#include "umbra/base/error.hpp"
#include "umbra/base/vec.hpp"

namespace umbra::scenarios::internal {

class UnitWriter {
public:
    template <class T>
    void put(const T& v) {
        static_assert(std::is_trivially_copyable<T>::value, "raw bytes only");
        m_out.append(reinterpret_cast<const char*>(&v), sizeof v);
    }
    void put(const Vec3& v) { put(v.x), put(v.y), put(v.z); }
    void put(const std::complex<double>& c) { put(c.real()), put(c.imag()); }
    template <class T>
    void put_n(const T* v, std::size_t n) {
        static_assert(std::is_trivially_copyable<T>::value, "raw bytes only");
        m_out.append(reinterpret_cast<const char*>(v), n * sizeof(T));
    }
    std::string take() { return std::move(m_out); }

private:
    std::string m_out;
};

/// Reads what UnitWriter wrote; a file shorter than its contents is an InputError naming it (a killed run).
class UnitReader {
public:
    UnitReader(const std::string& bytes, const std::string& file) : m_bytes(bytes), m_file(file) {}
    template <class T>
    T get() {
        T v;
        get_n(&v, 1);
        return v;
    }
    template <class T>
    void get_n(T* v, std::size_t n) {
        static_assert(std::is_trivially_copyable<T>::value, "raw bytes only");
        if ((m_bytes.size() - m_at) / sizeof(T) < n) throw InputError(m_file, "a work unit file cut short (a killed run?)");
        if (n == 0) return;   // `v` may be an empty vector's data(), a null pointer memcpy may not be given
        std::memcpy(static_cast<void*>(v), m_bytes.data() + m_at, n * sizeof(T));
        m_at += n * sizeof(T);
    }
    Vec3 vec3() {
        const double x = get<double>(), y = get<double>(), z = get<double>();
        return {x, y, z};
    }
    std::complex<double> complex() {
        const double re = get<double>(), im = get<double>();
        return {re, im};
    }
    bool at_end() const { return m_at == m_bytes.size(); }
    /// A count read from the file, checked against what is left: `n` records of at least `min_bytes` each must fit
    /// in the rest of the file (so that a corrupted count is this error, never an allocation of its size).
    std::size_t count(std::uint64_t n, std::size_t min_bytes, const char* what) const {
        const std::size_t left = m_bytes.size() - m_at;
        if (min_bytes > 0 && n > left / min_bytes)
            throw InputError(m_file, "a work unit file that announces " + std::to_string(n) + " " + what + " in " +
                                         std::to_string(left) + " remaining bytes (a corrupted file?)");
        return std::size_t(n);
    }

private:
    const std::string& m_bytes;
    const std::string& m_file;
    std::size_t m_at = 0;
};

}  // namespace umbra::scenarios::internal
