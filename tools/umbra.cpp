// umbra — command-line entry point. Thin: each command lives in its own cmd_*.cpp; errors are reported here.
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
    umbra::tools::Action action;
    umbra::tools::register_run(app, action);
    umbra::tools::register_reconstruct(app, action);
    umbra::tools::register_sky(app, action);
    umbra::tools::register_scene(app, action);
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        return app.exit(e);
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
