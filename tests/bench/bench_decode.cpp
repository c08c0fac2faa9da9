// bench_decode: how fast the native decoder applies a stream's records, on one thread and on two
// (StreamDecoder::set_pipelined: the records read on one, their synthesis on a helper), side by
// side in the same run on the same files.
//
//   bench_decode OUT_DIR FILE.lod [FILE.lod ...] [--repeat R]
//
// For each file, R rounds alternating the two modes (one thread, then two), each decoding every
// record and the final corrections from a decoder holding the base (opened once; the timing is
// the records only: the lattice's set-up at the first chunk included, the file and Draco not).
// Checks that both modes end with the same values, bit for bit. Prints the median of each mode,
// records/s, the ratio, and peak RSS growth; writes bench_decode.csv.
#include <sys/resource.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "bench_common.hpp"
#include "lodglobe/lod_dataset.hpp"

using namespace lodglobe;
using bench::decode_whole_stream;
using bench::median;

namespace {

[[noreturn]] void usage(const std::string& why) {
  std::fprintf(stderr, "bench_decode: %s\nusage: bench_decode OUT_DIR FILE.lod [FILE.lod ...] [--repeat R]\n", why.c_str());
  std::exit(2);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) usage("give an output directory and at least one .lod file");
  const std::string out = argv[1];
  std::vector<std::string> files;
  int repeat = 3;
  for (int i = 2; i < argc; ++i) {
    if (std::strcmp(argv[i], "--repeat") == 0 && i + 1 < argc) {
      repeat = std::atoi(argv[++i]);
      if (repeat < 1 || repeat > 100) usage("--repeat must be 1..100");
    } else if (argv[i][0] == '-') {
      usage(std::string("unknown flag ") + argv[i]);
    } else {
      files.push_back(argv[i]);
    }
  }
  if (files.empty()) usage("no .lod file given");
  std::filesystem::create_directories(out);
  std::ofstream csv(out + "/bench_decode.csv");
  csv << "file,n,m,k,records,one_thread_s,two_threads_s,one_thread_records_per_s,two_threads_records_per_s,ratio,same_values\n";
  std::printf("%-40s %9s %2s %9s | %9s %12s | %9s %12s | %6s | %s\n", "file", "n", "K", "records", "1 thread", "records/s",
              "2 threads", "records/s", "ratio", "values");
  bool all_same = true;
  for (const std::string& path : files) {
    const LodDataset d = LodDataset::open(path);
    const double records = double(d.n() - d.m());
    std::vector<double> one, two;
    bool same = true, helper_ran = true;
    for (int round = 0; round < repeat; ++round) {
      const bench::DecodeRun a = decode_whole_stream(d, false);
      const bench::DecodeRun b = decode_whole_stream(d, true);
      one.push_back(a.seconds);
      two.push_back(b.seconds);
      same = same && a.values == b.values;
      helper_ran = helper_ran && b.helper_records == d.n() - d.m();
    }
    all_same = all_same && same;
    const double s1 = median(one), s2 = median(two);
    const std::string name = std::filesystem::path(path).filename().string();
    std::printf("%-40s %9llu %2d %9.0f | %8.2fs %12.0f | %8.2fs %12.0f | %6.2f | %s%s\n", name.c_str(),
                (unsigned long long)d.n(), d.params().k, records, s1, records / s1, s2, records / s2, s1 / s2,
                same ? "identical" : "DIFFERENT", helper_ran ? "" : " (no helper thread: ran on one)");
    csv << name << "," << d.n() << "," << d.m() << "," << d.params().k << "," << records << "," << s1 << "," << s2 << ","
        << records / s1 << "," << records / s2 << "," << s1 / s2 << "," << (same ? 1 : 0) << "\n";
  }
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  std::printf("(median of %d rounds each, alternating; peak RSS of the process %.0f MiB; target >= 3 M records/s native)\n", repeat,
              double(ru.ru_maxrss) / 1024.0);
  return all_same ? 0 : 1;
}
