// libFuzzer target: the fact-file reader. The first byte chooses the relation's column types, the
// delimiter and headers; the rest is the file's text.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include "reasoner/engine.h"

using namespace restock::reasoner;

namespace {

std::string dir;

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  char pattern[] = "/tmp/restock-fuzz-facts-XXXXXX";
  if (!mkdtemp(pattern)) std::abort();
  dir = pattern;
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  static const char* const columns[] = {
      "a:symbol",
      "a:number",
      "a:unsigned",
      "a:float",
      "a:symbol, b:number",
      "a:number, b:float, c:unsigned",
      "a:symbol, b:symbol, c:float",
      "",
  };
  static const char* const params[] = {"", "(delimiter=\",\")", "(headers=true)", "(delimiter=\"::\")"};
  std::uint8_t choice = data[0];
  std::string program = std::string(".decl f(") + columns[choice % 8] + ")\n.input f" + params[(choice / 8) % 4] +
                        "\n.decl g(n:number)\ng(n) :- n = count : { f(" +
                        (choice % 8 == 7     ? ""
                         : (choice % 8) < 4  ? "_"
                         : (choice % 8) == 4 ? "_, _"
                                             : "_, _, _") +
                        ") }.\n.output g\n";
  {
    std::ofstream file(dir + "/f.facts", std::ios::binary | std::ios::trunc);
    file.write(reinterpret_cast<const char*>(data + 1), static_cast<std::streamsize>(size - 1));
  }
  Engine engine;
  engine.set_fact_dir(dir);
  engine.set_output_dir("-");
  engine.set_warnings(false);
  if (engine.load_string(program, "fuzz.dl") && engine.evaluate()) {
    std::ostringstream out;
    engine.write_outputs(out);
    (void)engine.text_tuples("f");
  }
  (void)engine.diagnostics().format_all();
  return 0;
}
