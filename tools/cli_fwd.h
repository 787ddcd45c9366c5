// CLI11's App, declared: the headers whose functions add options to a command take a CLI::App&
// without including <CLI/CLI.hpp> (about 4 s of compile at -O2 in every unit that includes it).
// The units that build options include <CLI/CLI.hpp> themselves.
#pragma once

namespace CLI {
class App;
}
