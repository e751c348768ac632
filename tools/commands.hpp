// One .cpp per umbra command. Each registers its subcommand and, when parsed, sets `action` to its body.
#pragma once
#include <CLI/CLI.hpp>

#include <functional>
#include <string>

#include "umbra/base/memory_budget.hpp"

namespace umbra::tools {

using Action = std::function<int()>;

void register_run(CLI::App& app, Action& action);
void register_reconstruct(CLI::App& app, Action& action);
void register_sky(CLI::App& app, Action& action);
void register_scene(CLI::App& app, Action& action);

/// --max-memory SIZE on a command (base/memory_budget.hpp): the text is kept and applied by apply_max_memory when the
/// command runs, so a bad size is an InputError like any other.
inline void add_max_memory_option(CLI::App* cmd, std::string& text) {
    cmd->add_option("--max-memory", text,
                    "refuse inputs whose estimated memory exceeds SIZE (e.g. 8G, 512M; default 3/4 of the machine's "
                    "physical memory)");
}
inline void apply_max_memory(const std::string& text) {
    if (!text.empty()) set_memory_limit(parse_memory_size(text, "--max-memory"));
}

}  // namespace umbra::tools
