// Fault injection for the crash tests (tests/server/resume_test.cc). Failpoint("name") blocks the
// calling thread for good when the environment variable DEMD_FAILPOINT is "name" or "name:N" (the
// N-th time it is reached), after logging "failpoint NAME reached", so that a test can kill -9
// demd at exactly that moment. Without the variable it costs a comparison.
#pragma once

namespace dem {

void Failpoint(const char* name);

}  // namespace dem
