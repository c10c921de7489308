// libFuzzer harness: any bytes as a fault setting (chore run --faults, chore campaign --faults):
// parsed as chore reads a JSON object given on the command line, then, if it is accepted, applied
// to the built-in home's world. A crash, a hang, undefined behaviour or an exception other than
// the usage error that exits 2 is a finding.
#include <cstddef>
#include <cstdint>
#include <string>

#include "chore/error.hpp"
#include "chore/home.hpp"
#include "faults.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const chore::home::Home home = chore::home::loadHome(chore::home::defaultHomePath());
  std::string text(reinterpret_cast<const char*>(data), size);
  if (text.empty() || text.front() != '{') text.insert(text.begin(), '{');  // the JSON path, not a file name
  try {
    const chore::cli::FaultSpec f = chore::cli::parseFaults(text);
    chore::home::Home world = home;
    chore::cli::applyWorldFaults(world, f, "kitchen_window");
    (void)chore::cli::faultsJson(f).dump();
  } catch (const chore::UsageError&) {
  }
  return 0;
}
