// Shared pieces of the Python bindings (_umbra): numpy arrays that own their memory, the GIL-aware poll that turns
// Ctrl-C into KeyboardInterrupt, and the registration functions of each part.
#pragma once
#include <memory>
#include <stdexcept>
#include <vector>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "umbra/scenarios/run_results.hpp"

namespace umbra::python {

namespace py = pybind11;

/// A 1-D array that owns `v` (moved into a capsule): it stays valid whatever happens to the C++ object it came from.
template <class T>
py::array_t<T> owned_array(std::vector<T>&& v, std::vector<py::ssize_t> shape = {}) {
    auto* heap = new std::vector<T>(std::move(v));
    py::capsule owner(heap, [](void* p) { delete static_cast<std::vector<T>*>(p); });
    if (shape.empty()) shape = {py::ssize_t(heap->size())};
    std::vector<py::ssize_t> strides(shape.size());
    py::ssize_t stride = sizeof(T);
    for (std::size_t k = shape.size(); k-- > 0;) {
        strides[k] = stride;
        stride *= shape[k];
    }
    return py::array_t<T>(shape, strides, heap->data(), owner);
}

/// Thrown by `poll` (below) on the calling thread when Python has a pending signal whose handler raised (Ctrl-C:
/// KeyboardInterrupt); the Python error is kept and restored by `rethrow_interrupt` once the GIL is held again.
struct Interrupted : std::exception {
    const char* what() const noexcept override { return "interrupted"; }
};

/// State of one interruptible call: `poll()` may be called with the GIL released; `finish()` (GIL held) raises the
/// stored Python error.
class Interruptible {
public:
    /// Checks for pending signals (only the main thread runs Python's handlers); throws Interrupted when a handler
    /// raised. Called from the thread that released the GIL.
    void poll();
    /// Restores the Python error that `poll` stored and throws error_already_set. GIL held.
    [[noreturn]] void raise();

private:
    PyObject *m_type = nullptr, *m_value = nullptr, *m_trace = nullptr;
};

/// Runs f with the GIL released; an Interrupted from its polls becomes the Python exception the handler raised.
template <class F>
auto interruptible(F&& f) {
    Interruptible state;
    try {
        py::gil_scoped_release release;
        return f(state);
    } catch (const Interrupted&) {
        state.raise();
    }
}

/// The results of a study or a trace, shared by the Python objects that read them.
using SharedResults = std::shared_ptr<const scenarios::RunResults>;

void register_errors(py::module_& m);
void register_scenario(py::module_& m);
void register_results(py::module_& m);
void register_scene(py::module_& m);
void register_sky(py::module_& m);

}  // namespace umbra::python
