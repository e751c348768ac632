// umbra — command-line entry point. Thin: each command lives in its own cmd_*.cpp; errors are reported here.
// Exit status: 0 success (and --help, --version), 2 bad input (a command-line error or an InputError, "error: …" on
// stderr), 1 an internal error; a command may define others (run: 3 when the scene mesh checks fail; scene: 3 when
// the certificate fails).
#include <exception>
#include <iostream>
#include <string>

#include "commands.hpp"
#include "umbra/base/error.hpp"
#include "umbra/base/version.hpp"

int main(int argc, char** argv) {
    CLI::App app{"umbra - ray-tracing propagation workbench"};
    app.set_version_flag("--version", std::string("umbra ") + umbra::version_string);
    app.require_subcommand(1);
    app.footer("Exit status: 0 success, 2 bad input (command line or data; \"error: ...\" on stderr), 3 scene mesh "
               "checks failed (run) or certificate failed (scene), 1 internal error.");
    umbra::tools::Action action;
    umbra::tools::register_run(app, action);
    umbra::tools::register_reconstruct(app, action);
    umbra::tools::register_sky(app, action);
    umbra::tools::register_scene(app, action);
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        // --help and --version are "errors" with exit code 0: CLI11 prints them. Every real command-line error is
        // bad input, reported like an InputError: "error: …" on stderr, exit status 2.
        if (e.get_exit_code() == 0) return app.exit(e);
        std::cerr << "error: " << e.what() << "\n(run with --help for the usage)\n";
        return 2;
    }
    try {
        return action ? action() : 0;
    } catch (const umbra::InputError& e) {
        std::cerr << "error: " << e.what() << "\n";
        return 2;
    } catch (const std::exception& e) {
        std::cerr << "error: internal: " << e.what() << "\n";
        return 1;
    }
}
