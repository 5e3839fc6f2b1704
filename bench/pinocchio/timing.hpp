// Timing code of the Pinocchio benchmark harnesses, included by harness.cpp and corpus.cpp
// (one translation unit each, hence the unnamed namespace): the dead-code sinks, the thread
// CPU and wall clocks, and timeIt (calibrated batches, one warm-up batch, medians).

#pragma once

#include <algorithm>
#include <chrono>
#include <time.h>
#include <vector>

namespace {

// --- sinks against dead-code elimination ----------------------------------------------
// The compiler must assume the asm reads (and may modify) everything behind the pointer,
// so the algorithm's stores into Data cannot be dropped; and one element of each result
// feeds a volatile checksum printed at the end.
template <class T>
inline void escape(T* p) {
  asm volatile("" : : "g"(p) : "memory");
}
volatile double g_sink = 0.0;

// --- timing ------------------------------------------------------------------------------
struct Timing {
  double median, min, max;  // thread CPU time per call [ns]
  double median_wall, min_wall;
  long calls;
  int batches;
};

struct Span {
  double cpu, wall;  // ns
};

inline double threadCpuNs() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e9 + ts.tv_nsec;
}

using Clock = std::chrono::steady_clock;

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  size_t n = v.size();
  return (n % 2) ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Times call(state) cycling over b.states (B: each harness's Bench, of which only .states
// is used); D is the pinocchio::Data the calls write into, passed to escape after each call.
template <class B, class D, class F>
Timing timeIt(const B& b, D& data, F&& call, int batches, double batch_ms) {
  const size_t ns = b.states.size();
  auto run = [&](long calls) -> Span {
    size_t s = 0;
    double acc = 0.0;
    const double c0 = threadCpuNs();
    const auto t0 = Clock::now();
    for (long i = 0; i < calls; ++i) {
      acc += call(b.states[s]);
      escape(&data);
      if (++s == ns) s = 0;
    }
    const auto t1 = Clock::now();
    const double c1 = threadCpuNs();
    g_sink = g_sink + acc;
    return Span{c1 - c0, std::chrono::duration<double, std::nano>(t1 - t0).count()};
  };
  // Calibrate the batch size (also the warm-up): grow until a batch takes >= 1/8 batch_ms.
  long calls = (long)ns;
  for (;;) {
    double t = run(calls).cpu;
    if (t >= batch_ms * 1e6 / 8 || calls > (1L << 40)) {
      calls = std::max<long>((long)ns, (long)(calls * (batch_ms * 1e6 / std::max(t, 1.0))));
      calls = (calls + (long)ns - 1) / (long)ns * (long)ns;  // whole cycles over the states
      break;
    }
    calls *= 2;
  }
  run(calls);  // one full-size warm-up batch
  std::vector<double> cpu, wall;
  for (int k = 0; k < batches; ++k) {
    Span sp = run(calls);
    cpu.push_back(sp.cpu / (double)calls);
    wall.push_back(sp.wall / (double)calls);
  }
  return {median(cpu), *std::min_element(cpu.begin(), cpu.end()), *std::max_element(cpu.begin(), cpu.end()),
          median(wall), *std::min_element(wall.begin(), wall.end()), calls, batches};
}

}  // namespace
