// libFuzzer harness: any bytes as a home file (chore run --home and every command that reads one),
// read by loadHome from a file as the commands read it; an accepted home is written back and read
// again (the round trip must hold). A crash, a hang, undefined behaviour or an exception other
// than HomeError (exit 2) is a finding.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "chore/home.hpp"
#include "fuzz_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = inputFile("home.json", data, size);
  if (path.empty()) return 0;
  try {
    const chore::home::Home h = chore::home::loadHome(path);
    (void)chore::home::geometryProblems(h);
    const std::string again = path + ".again.json";
    chore::home::saveHome(h, again);
    const chore::home::Home h2 = chore::home::loadHome(again);
    if (h2.digest != h.digest) std::abort();  // a written home must read back the same
  } catch (const chore::home::HomeError&) {
  }
  return 0;
}
