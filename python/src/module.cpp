// _umbra: the compiled half of the `umbra` Python package (umbra/__init__.py is the other half).
#include <regex>

#include "bindings.hpp"
#include "umbra/base/error.hpp"
#include "umbra/base/version.hpp"

namespace umbra::python {

void Interruptible::poll() {
    py::gil_scoped_acquire acquire;
    if (PyErr_CheckSignals() != 0) {
        PyErr_Fetch(&m_type, &m_value, &m_trace);
        throw Interrupted();
    }
}

void Interruptible::raise() {
    if (m_type) PyErr_Restore(m_type, m_value, m_trace);
    else PyErr_SetNone(PyExc_KeyboardInterrupt);
    m_type = m_value = m_trace = nullptr;
    throw py::error_already_set();
}

namespace {
PyObject* g_input_error = nullptr;
}

void register_errors(py::module_& m) {
    // umbra.InputError(ValueError): str() is the C++ what() ("LOCATION: MESSAGE", as the CLI prints after "error: ");
    // attributes location, message, file, line, column (None when the location has none), key (the dotted scenario
    // key the message starts with, or None).
    g_input_error = PyErr_NewExceptionWithDoc(
        "umbra.InputError",
        "Bad input (a scenario, a data file, an argument): the same checks and messages as the umbra CLI.",
        PyExc_ValueError, nullptr);
    m.attr("InputError") = py::handle(g_input_error);
    py::register_exception_translator([](std::exception_ptr p) {
        try {
            if (p) std::rethrow_exception(p);
        } catch (const InputError& e) {
            py::object type = py::reinterpret_borrow<py::object>(g_input_error);
            py::object inst = type(e.what());
            inst.attr("location") = e.location();
            inst.attr("message") = e.message();
            py::object file = py::none(), line = py::none(), column = py::none(), key = py::none();
            std::smatch sm;
            static const std::regex file_line_col(R"(^(.*):(\d+):(\d+)$)"), file_line(R"(^(.*):(\d+)$)");
            static const std::regex dotted_key(R"(^([A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*|\[\d+\])+) )");
            const std::string& loc = e.location();
            if (std::regex_match(loc, sm, file_line_col)) {
                file = py::str(sm[1].str());
                line = py::int_(std::stol(sm[2].str()));
                column = py::int_(std::stol(sm[3].str()));
            } else if (std::regex_match(loc, sm, file_line)) {
                file = py::str(sm[1].str());
                line = py::int_(std::stol(sm[2].str()));
            } else if (!loc.empty() && loc.rfind("--", 0) != 0) {
                file = py::str(loc);
            }
            if (std::regex_search(e.message(), sm, dotted_key)) key = py::str(sm[1].str());
            inst.attr("file") = file;
            inst.attr("line") = line;
            inst.attr("column") = column;
            inst.attr("key") = key;
            PyErr_SetObject(g_input_error, inst.ptr());
        }
    });
}

}  // namespace umbra::python

PYBIND11_MODULE(_umbra, m) {
    using namespace umbra::python;
    m.doc() = "umbra's C++ API for Python (use the `umbra` package, which wraps this module)";
    m.attr("__version__") = umbra::version_string;
    register_errors(m);
    register_scenario(m);
    register_results(m);
    register_scene(m);
    register_sky(m);
}
