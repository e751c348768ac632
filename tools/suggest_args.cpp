// "error: unknown subcommand 'rnu'; did you mean 'run'?": the command line is checked against the registered
// subcommands and long options before CLI11 parses it, so that a typo gets a suggestion (exit status 2).
#include <string>
#include <vector>

#include "commands.hpp"
#include "umbra/scenarios/suggest.hpp"

namespace umbra::tools {

namespace {

std::vector<std::string> long_options(const CLI::App& app) {
    std::vector<std::string> names;
    for (const CLI::Option* o : app.get_options())
        for (const auto& n : o->get_lnames()) names.push_back("--" + n);
    return names;
}

bool contains(const std::vector<std::string>& v, const std::string& s) {
    for (const auto& x : v)
        if (x == s) return true;
    return false;
}

/// "unknown WHAT 'TYPED'[ for 'CONTEXT']; did you mean 'NEAR'?" — or the known names when none is near.
std::string with_suggestion(const std::string& what, const std::string& typed, const std::string& context,
                            const std::vector<std::string>& known) {
    // A name too long to be a typo is shown shortened: the message stays one line.
    const std::string shown = typed.size() <= scenarios::kMaxSuggestLength
                                  ? typed
                                  : typed.substr(0, scenarios::kMaxSuggestLength) + "... (" +
                                        std::to_string(typed.size()) + " characters)";
    std::string msg = "unknown " + what + " '" + shown + "'" + (context.empty() ? "" : " for '" + context + "'");
    const std::string near = scenarios::nearest_name(typed, known);
    if (!near.empty()) return msg + "; did you mean '" + near + "'?";
    msg += " (known:";
    for (const auto& k : known) msg += " " + k;
    return msg + ")";
}

}  // namespace

std::string unknown_argument(const CLI::App& app, int argc, const char* const* argv) {
    std::vector<std::string> commands;
    for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; })) commands.push_back(sub->get_name());
    const std::vector<std::string> top_options = long_options(app);
    const CLI::App* current = nullptr;  // the subcommand once seen
    std::vector<std::string> options = top_options;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--") break;  // the rest are positional
        if (a.rfind("--", 0) == 0) {
            const std::string name = a.substr(0, a.find('='));
            if (!contains(options, name) && !(current && contains(top_options, name)))
                return with_suggestion("option", name, current ? current->get_name() : "", options);
            continue;
        }
        if (current || a.empty() || a[0] == '-') continue;  // a value, a short option or a subcommand's argument
        // The first word that is not an option is the subcommand.
        if (!contains(commands, a)) return with_suggestion("subcommand", a, "", commands);
        for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; }))
            if (sub->get_name() == a) current = sub;
        options = long_options(*current);
    }
    return "";
}

}  // namespace umbra::tools
