// facemorph head --subject-seed N [--sex f|m] [--fat F] [--size S] --out head.ply
//   --landmarks-out L.json [--series-dir DIR] [--png P.png]
// One generated head with its true landmarks, or (--series-dir) the ten-step fattening series of
// that identity: DIR/head_fat<k>.ply and DIR/landmarks_fat<k>.json, k = 0..9.
#include <cstdio>
#include <memory>
#include <string>

#include "sim/head_generator.h"
#include "sim/preview.h"
#include "storage/files/landmarks_json.h"
#include "storage/files/ply.h"
#include "storage/files/png_image.h"
#include "tools/commands.h"
#include "tools/head_options.h"

namespace fm::tools {
namespace {

struct HeadOptions {
  HeadChoice head;
  std::string out, landmarks_out, series_dir, png;
};

int fail(const std::string& what) {
  std::fprintf(stderr, "facemorph head: %s\n", what.c_str());
  return kExitBadInput;
}

int write_series(const HeadOptions& o) {
  std::error_code ec;
  std::filesystem::create_directories(o.series_dir, ec);
  if (ec) return fail("cannot create " + o.series_dir + ": " + ec.message());
  for (int k = 0; k < 10; ++k) {  // fat = k / 9, as sim::fattening_series(p, 10)
    HeadChoice c = o.head;
    c.fat = k / 9.0;
    auto head = load_head(c);
    if (!head) return fail(head.error().message);
    const std::filesystem::path dir(o.series_dir);
    if (auto s = write_ply(dir / ("head_fat" + std::to_string(k) + ".ply"), head->mesh); !s) return fail(s.error().message);
    if (auto s = write_landmarks_json(dir / ("landmarks_fat" + std::to_string(k) + ".json"), head->landmarks); !s) {
      return fail(s.error().message);
    }
  }
  std::printf("facemorph head: fattening series of 10 heads written to %s\n", o.series_dir.c_str());
  return kExitOk;
}

int run_head(const HeadOptions& o) {
  if (!o.series_dir.empty()) return write_series(o);
  if (o.out.empty() || o.landmarks_out.empty()) return fail("--out and --landmarks-out are required (or --series-dir)");
  auto head = load_head(o.head);
  if (!head) return fail(head.error().message);
  if (auto s = write_ply(o.out, head->mesh); !s) return fail(s.error().message);
  if (auto s = write_landmarks_json(o.landmarks_out, head->landmarks); !s) return fail(s.error().message);
  if (!o.png.empty()) {
    const Intrinsics K;
    const auto img = sim::shaded_preview(head->mesh, K, 0.75);
    if (auto s = write_png(o.png, img, K.width, K.height, 1); !s) return fail(s.error().message);
  }
  std::printf("facemorph head: %s, %zu vertices, IPD %.1f mm -> %s, %s\n", head->description.c_str(),
              head->mesh.num_vertices(), 1e3 * sim::interpupillary_distance(head->landmarks), o.out.c_str(),
              o.landmarks_out.c_str());
  return kExitOk;
}

}  // namespace

void add_head_command(CLI::App& app, Runner& chosen) {
  auto o = std::make_shared<HeadOptions>();
  CLI::App* sub = app.add_subcommand("head", "generate an anatomical head with its true landmarks");
  sub->add_option("--subject-seed", o->head.subject_seed, "identity")->capture_default_str();
  sub->add_option("--family", o->head.family, "ours (sim/head_generator) or foreign (sim/foreign_head)")
      ->check(CLI::IsMember({"ours", "foreign"}))
      ->capture_default_str();
  sub->add_option("--sex", o->head.sex, "f or m")->check(CLI::IsMember({"f", "m"}))->capture_default_str();
  sub->add_option("--fat", o->head.fat, "adiposity 0..1")->check(CLI::Range(0.0, 1.0))->capture_default_str();
  sub->add_option("--size", o->head.size, "overall scale 0.8..1.2")->check(CLI::Range(0.8, 1.2))->capture_default_str();
  sub->add_option("--out", o->out, "head mesh (PLY, metres)");
  sub->add_option("--landmarks-out", o->landmarks_out, "true landmarks (JSON, metres)");
  sub->add_option("--series-dir", o->series_dir, "write the ten-step fattening series of this identity instead");
  sub->add_option("--png", o->png, "also write a shaded front view as PNG");
  sub->callback([o, &chosen] { chosen = [o] { return run_head(*o); }; });
}

}  // namespace fm::tools
