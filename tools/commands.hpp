// One .cpp per umbra command. Each registers its subcommand and, when parsed, sets `action` to its body.
#pragma once
#include <CLI/CLI.hpp>

#include <functional>

namespace umbra::tools {

using Action = std::function<int()>;

void register_run(CLI::App& app, Action& action);
void register_reconstruct(CLI::App& app, Action& action);
void register_sky(CLI::App& app, Action& action);
void register_scene(CLI::App& app, Action& action);

}  // namespace umbra::tools
