// libFuzzer harness: any bytes as a household command (chore run "...", chore send, a
// mission_command_t), parsed by parseCommand against the built-in knowledge base and home as
// the executive parses it. A crash, a hang, undefined behaviour, an exception other than the
// usage error (exit 2), or an error message that carries a control character or more than a
// bounded share of the input is a finding.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "chore/error.hpp"
#include "chore/executive.hpp"
#include "chore/home.hpp"
#include "chore/knowledge.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string path = "/tmp/chore_fuzz_command_" + std::to_string(getpid()) + ".sqlite";
  static const chore::kb::KnowledgeBase kb(path);
  static const chore::home::Home home = chore::home::loadHome(chore::home::defaultHomePath());
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const chore::ParsedCommand c = chore::parseCommand(text, kb, home);
    if (c.kind != "chore" && c.kind != "stop" && c.kind != "status") std::abort();
  } catch (const chore::UsageError& e) {
    const std::string m = e.what();
    for (unsigned char ch : m)
      if (ch < 0x20 || ch == 0x7f) std::abort();  // an error must not carry a terminal escape
    if (m.size() > 2000) std::abort();            // nor the input at length
  }
  return 0;
}
