// umbra — command-line entry point. Thin: each command lives in its own cmd_*.cpp; errors are reported here.
// Exit status (ExitStatus in commands.hpp): 0 success (and --help, --version), 1 an internal error, 2 bad input (a
// command-line error or an InputError, "error: …" on stderr), 3 a failed check (the scene certificate of run, scene
// and GNSS studies; a surface that is not a closed manifold in reconstruct).
#include <exception>
#include <iostream>
#include <string>

#include "commands.hpp"
#include "umbra/base/error.hpp"

int main(int argc, char** argv) {
    using namespace umbra::tools;
    CLI::App app{"umbra - ray-tracing propagation workbench"};
    app.set_version_flag("--version", [] { return version_text(); }, "print the versions of umbra and its libraries");
    app.require_subcommand(1);
    app.footer(exit_status_help);
    Action action;
    register_run(app, action);
    register_reconstruct(app, action);
    register_sky(app, action);
    register_scene(app, action);
    // A mistyped subcommand or option: "error: unknown subcommand 'rnu'; did you mean 'run'?", before CLI11's own
    // message (which has no suggestion).
    if (const std::string unknown = unknown_argument(app, argc, argv); !unknown.empty()) {
        std::cerr << "error: " << unknown << "\n(run with --help for the usage)\n";
        return exit_bad_input;
    }
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        // --help and --version are "errors" with exit code 0: CLI11 prints them. Every real command-line error is
        // bad input, reported like an InputError: "error: …" on stderr, exit status 2.
        if (e.get_exit_code() == 0) return app.exit(e);
        std::cerr << "error: " << e.what() << "\n(run with --help for the usage)\n";
        return exit_bad_input;
    }
    try {
        return action ? action() : exit_ok;
    } catch (const umbra::InputError& e) {
        std::cerr << "error: " << e.what() << "\n";
        return exit_bad_input;
    } catch (const std::exception& e) {
        std::cerr << "error: internal: " << e.what() << "\n";
        return exit_internal_error;
    }
}
