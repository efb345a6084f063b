// One libFuzzer entry point, compiled once per target with DEEPBIN_FUZZ_TARGET naming the
// check of fuzz_checks.hpp to run (an escaping exception aborts: libFuzzer saves the input).
#include "fuzz/fuzz_targets.hpp"

#ifndef DEEPBIN_FUZZ_TARGET
#error "compile with -DDEEPBIN_FUZZ_TARGET=\"<target name>\""
#endif

// assimp 5.2 leaks a few allocations on some malformed OBJ/STL files (inside libassimp, not
// ours): suppressed so that the fuzzers look for crashes and for leaks of our own code.
extern "C" const char* __lsan_default_suppressions() { return "leak:libassimp.so\n"; }

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const deepbin::fuzz::Target& target = deepbin::fuzz::targetNamed(DEEPBIN_FUZZ_TARGET);
  target.check(data, size);
  return 0;
}
