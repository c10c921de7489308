// libFuzzer harness: any bytes as a file for chore kb import (JSON or YAML), read by parseImport as
// the command reads it and, when that accepts it, imported as a dry run into a knowledge base of
// its own. A crash, a hang, undefined behaviour, unbounded memory or an exception other than the
// usage and input errors that exit 2 is a finding; so is a dry run that changed the database.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "chore/error.hpp"
#include "chore/knowledge.hpp"
#include "kb_import.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string path = "/tmp/chore_fuzz_kb_" + std::to_string(getpid()) + ".sqlite";
  static chore::kb::KnowledgeBase kb(path);  // created and seeded once
  static const std::string before = kb.exportJson().dump();
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const nlohmann::json doc = chore::cli::parseImport(text, "fuzz.yaml");
    (void)kb.importJson(doc, true);
  } catch (const chore::UsageError&) {
  } catch (const chore::kb::KbError& e) {
    if (e.kind != chore::kb::KbError::Input) std::abort();  // locked, read-only or I/O: not the input's fault
  }
  static long n = 0;
  if (++n % 1000 == 0 && kb.exportJson().dump() != before) std::abort();  // a dry run changed it
  return 0;
}
