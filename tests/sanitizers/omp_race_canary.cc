// A deliberate data race between two OpenMP threads: scripts/test-sanitizers builds it as the tsan
// stage builds the project (clang, libomp, Archer) and requires ThreadSanitizer to report it, so
// that a setup which stopped seeing races (a missing Archer, a changed option) fails CI instead of
// passing silently.
#include <omp.h>

#include <cstdio>

int main() {
  int shared = 0;
#pragma omp parallel num_threads(2)
  shared += omp_get_thread_num() + 1;  // unsynchronised read-modify-write by both threads
  std::printf("%d\n", shared);
  return 0;
}
