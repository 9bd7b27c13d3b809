// langrrt-plan: the standalone planner (DESIGN §6). It reads an episode, loads an exported
// lexicon through libtorch, plans with the network as guide, judges the returned path with the
// oracle, and prints what `langrrt plan --json` prints. No Python at run time.
#include <png.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "language/oracle.h"
#include "planner/run.h"
#include "torchscript/lexicon.h"
#include "torchscript/torch_guide.h"
#include "world/errors.h"
#include "world/json_file.h"
#include "world/render.h"
#include "world/world.h"

namespace fs = std::filesystem;
using langrrt::InputError;
using Json = nlohmann::json;

namespace {

constexpr int kEpisodeVersion = 1;  ///< python/langrrt/io.py: EPISODE_VERSION

const char* kUsage =
    "usage: langrrt-plan --episode E --model EXPORT_DIR [--nodes N] [--seed S] [--json] [--out R.json] [--render PNG]\n"
    "\n"
    "Plans an episode with an exported lexicon (langrrt export) as the planner's guide, in C++ with\n"
    "libtorch and no Python, and judges the returned path with the oracle.\n"
    "\n"
    "The episode must hold its command as a tree (its \"tree\" field, an s-expression such as\n"
    "(grab (red ball))): parsing English stays in Python (langrrt parse, langrrt maps).\n"
    "\n"
    "  --episode E       episode JSON (langrrt maps writes them)\n"
    "  --model DIR       export folder with manifest.json (langrrt export --model M --out DIR)\n"
    "  --nodes N         tree nodes to build (default 500)\n"
    "  --seed S          the planner's seed (default 0)\n"
    "  --json            print the result as one JSON line (the fields of langrrt plan --json)\n"
    "  --out R.json      also write the result there (atomically)\n"
    "  --render PNG      draw the map, the search tree and the path\n"
    "\n"
    "Exit status: 0 planned (whatever the verdict), 2 bad input.\n";

struct Args {
  std::string episode, model, out, render;
  int nodes = 500;
  long long seed = 0;
  bool json = false;
};

long long parseInt(const std::string& flag, const std::string& v, long long lo, long long hi) {
  size_t used = 0;
  long long x = 0;
  try {
    x = std::stoll(v, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != v.size() || v.empty() || x < lo || x > hi)
    throw InputError(flag + ": expected an integer from " + std::to_string(lo) + " to " + std::to_string(hi) + ", got '" + v + "'");
  return x;
}

Args parseArgs(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string f = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw InputError(f + ": expected a value");
      return argv[++i];
    };
    if (f == "--help" || f == "-h") {
      std::cout << kUsage;
      std::exit(0);
    } else if (f == "--episode") {
      a.episode = value();
    } else if (f == "--model") {
      a.model = value();
    } else if (f == "--nodes") {
      a.nodes = static_cast<int>(parseInt(f, value(), 1, 1000000));
    } else if (f == "--seed") {
      a.seed = parseInt(f, value(), 0, (1LL << 62));
    } else if (f == "--json") {
      a.json = true;
    } else if (f == "--out") {
      a.out = value();
    } else if (f == "--render") {
      a.render = value();
    } else {
      throw InputError("unknown argument '" + f + "' (see --help)");
    }
  }
  if (a.episode.empty()) throw InputError("--episode: required");
  if (a.model.empty()) throw InputError("--model: required (an export folder: langrrt export)");
  return a;
}

/// Writes `path` through a temporary file beside it, so a reader never sees half of it.
template <typename Write>
void writeAtomic(const std::string& path, Write write) {
  const fs::path p(path);
  const fs::path tmp = p.parent_path() / ("." + p.filename().string() + ".tmp" + std::to_string(::getpid()));
  try {
    write(tmp.string());
    fs::rename(tmp, p);
  } catch (...) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw;
  }
}

void writePng(const std::string& path, const langrrt::Image& im) {
  writeAtomic(path, [&](const std::string& tmp) {
    png_image img{};
    img.version = PNG_IMAGE_VERSION;
    img.width = im.width;
    img.height = im.height;
    img.format = PNG_FORMAT_RGB;
    if (!png_image_write_to_file(&img, tmp.c_str(), 0, im.rgb.data(), 0, nullptr))
      throw InputError(path + ": cannot write PNG (" + std::string(img.message) + ")");
  });
}

Json loadEpisode(const std::string& path) {
  const Json ep = langrrt::readJsonFile(path, "cannot read the episode file");
  if (!ep.is_object()) throw InputError(path + ": expected a JSON object at the top level");
  if (!ep.contains("map")) throw InputError(path + ": map: missing field");
  if (ep.contains("version") && ep["version"] != kEpisodeVersion)
    throw InputError(path + ": version: unsupported episode version " + ep["version"].dump());
  if (!ep.contains("tree") || !ep["tree"].is_string() || ep["tree"].get<std::string>().empty())
    throw InputError(path + ": tree: the planner needs an episode with a command tree");
  return ep;
}

int run(const Args& a) {
  const Json ep = loadEpisode(a.episode);
  std::unique_ptr<langrrt::World> world;
  std::unique_ptr<langrrt::Oracle> oracle;
  const std::string tree = ep["tree"].get<std::string>();
  try {
    world = std::make_unique<langrrt::World>(langrrt::World::fromJson(ep["map"], "map"));
    oracle = std::make_unique<langrrt::Oracle>(*world, tree, world->initialState());
  } catch (const InputError& e) {
    throw InputError(a.episode + ": " + e.what());
  }
  auto lexicon = std::make_shared<langrrt::Lexicon>(a.model);
  std::unique_ptr<langrrt::TorchGuide> guide;
  try {
    guide = std::make_unique<langrrt::TorchGuide>(lexicon, *world, tree);
  } catch (const InputError& e) {
    throw InputError(a.episode + ": " + e.what());
  }
  langrrt::PlanRequest req;
  req.nodes = a.nodes;
  req.seed = static_cast<std::uint64_t>(a.seed);
  const langrrt::PlanOutcome o = langrrt::runPlanner(*world, *guide, oracle.get(), oracle->clauseCount(), req);

  static const char* g[] = {"keep", "open", "close"};
  Json r;
  r["success"] = o.success;
  r["nodes"] = o.nodes;
  r["iterations"] = o.iterations;
  r["seconds"] = std::round(o.seconds * 1e4) / 1e4;
  r["stop_prob"] = o.stop_prob;
  r["path"] = Json::array();
  for (const auto& s : o.states) r["path"].push_back({s.robot.pose.x, s.robot.pose.y, s.robot.pose.theta, s.robot.opening});
  r["moves"] = Json::array();
  for (const auto& m : o.moves) r["moves"].push_back({m.forward, m.lateral, m.turn, g[static_cast<int>(m.gripper)]});
  r["final_state"] = world->stateToJson(o.states.back());
  r["reason"] = o.success ? "" : o.reason;
  r["first_success_nodes"] = o.first_success_nodes ? Json(*o.first_success_nodes) : Json(nullptr);
  r["episode"] = a.episode;
  const std::string planner = lexicon->compositional() ? "ours" : "bow";
  r["planner"] = planner;
  r["seed"] = a.seed;
  r["command"] = ep.contains("command") ? ep["command"] : Json(nullptr);
  r["guide"] = "torchscript";
  r["model"] = a.model;

  if (!a.out.empty())
    writeAtomic(a.out, [&](const std::string& tmp) {
      std::ofstream f(tmp);
      f << r.dump(1) << "\n";
      if (!f) throw InputError(a.out + ": cannot write");
    });
  if (!a.render.empty()) {
    std::vector<langrrt::Overlay> overlays;
    for (const auto& e : o.tree) overlays.push_back({{{e[0], e[1]}, {e[2], e[3]}}, {120, 160, 200}, 0.012});
    langrrt::Overlay path{{}, {20, 20, 160}, 0.03};
    for (const auto& s : o.states) path.points.push_back({s.robot.pose.x, s.robot.pose.y});
    overlays.push_back(path);
    writePng(a.render, langrrt::renderMap(*world, world->initialState(), 80.0, overlays));
  }
  if (a.json) {
    std::cout << r.dump() << "\n";
  } else {
    char line[256];
    std::snprintf(line, sizeof line, "%s: %s; %d nodes in %.3f s; path of %zu moves; stop probability %.2f", planner.c_str(),
                  o.success ? "satisfied" : "not satisfied", o.nodes, o.seconds, o.moves.size(), o.stop_prob);
    std::cout << line << "\n";
    if (!o.success && !o.reason.empty()) std::cout << "why: " << o.reason << "\n";
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const Args a = parseArgs(argc, argv);
    at::set_num_threads(1);  // one core: batch-1 inference gains nothing from more
    return run(a);
  } catch (const InputError& e) {
    std::string msg = e.what();
    std::cerr << "error: " << msg.substr(0, msg.find('\n')) << "\n";
    return 2;
  } catch (const c10::Error& e) {
    std::string msg = e.what_without_backtrace();
    std::cerr << "error: libtorch: " << msg.substr(0, msg.find('\n')) << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 2;
  }
}
