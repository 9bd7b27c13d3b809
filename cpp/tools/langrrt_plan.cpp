// langrrt-plan: the standalone planner (DESIGN §6). It reads an episode, loads an exported
// lexicon through libtorch, plans with the network as guide, judges the returned path with the
// oracle, and prints what `langrrt plan --json` prints. No Python at run time.
#include <openssl/evp.h>
#include <png.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <unistd.h>
#include <vector>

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

const std::string kUsage =
    "usage: langrrt-plan --episode E --model DIR [--tree T] [--nodes N] [--seconds S] [--seed S] [--json] [--out R.json]\n"
    "                    [--render PNG]\n"
    "       langrrt-plan --episodes DIR --model DIR [--nodes N] [--seconds S] [--seed S] [--json]\n"
    "       langrrt-plan --planner rrt|oracle (--episode E | --episodes DIR) [--nodes N] [--seconds S] [--seed S] [--json] ...\n"
    "\n"
    "Plans an episode with an exported lexicon (langrrt export) as the planner's guide, in C++ with\n"
    "libtorch and no Python, and judges the returned path with the oracle. The baselines run the\n"
    "same way, without a model: plain RRT, and RRT+Oracle (the oracle's verdict as the stop).\n"
    "\n"
    "What is planned is a command's tree, an s-expression such as (grab (red ball)): the episode's\n"
    "(its \"tree\" field), or --tree's; parsing English stays in Python: `langrrt parse \"TEXT\"` prints\n"
    "a sentence's tree for --tree (or plan the sentence itself: langrrt plan --command TEXT). So this\n"
    "tool cannot check an episode's command against its tree (langrrt plan does, and refuses a file\n"
    "whose command was edited and whose tree was not): it prints the tree it planned.\n"
    "\n"
    "  --episode E       episode JSON (langrrt maps writes them)\n"
    "  --episodes DIR    every episode JSON in DIR (by name), the export loaded once: one result line each\n"
    "  --model DIR       a model folder (model.pt, with its export in DIR/torchscript, as make setup and\n"
    "                    langrrt export write it), or an export folder itself (manifest.json)\n"
    "  --planner P       model (default: the exported lexicon's, ours or bow), rrt or oracle\n"
    "  --tree T          plan this tree on the episode's map (each episode's, with --episodes) instead of\n"
    "                    the episode's own (default: the episode's \"tree\"; the JSON's command is then null)\n"
    "  --nodes N         tree nodes to build (default " + std::to_string(langrrt::kDefaultNodes) + ")\n"
    "  --seconds S       also stop the search after S seconds of planning, whichever of N nodes and S\n"
    "                    seconds comes first (default: no time budget; the result's stopped_by says\n"
    "                    which ended it: the same tree as without S where the nodes bind)\n"
    "  --seed S          the planner's seed (default 0)\n"
    "  --json            print the result as one JSON line (the fields of langrrt plan --json)\n"
    "  --out R.json      also write the result there (atomically); its folder must exist\n"
    "  --render PNG      draw the bare map, the search tree and the path; its folder must exist (langrrt\n"
    "                    render --episode E --path R.json --out X.png draws the plan with a title, the\n"
    "                    command's referents outlined, the start and end marked and a legend)\n"
    "\n"
    "Exit status: 0 planned (whatever the verdict), 2 bad input.\n";

struct Args {
  std::string episode, episodes, model, out, render;
  std::string tree;  ///< --tree: planned instead of the episode's (empty: the episode's)
  std::string planner = "model";  ///< model (the lexicon's guide), rrt or oracle
  int nodes = langrrt::kDefaultNodes;
  std::optional<double> seconds;  ///< the time budget (none: the node budget alone)
  long long seed = 0;
  bool json = false;
};

/// An output file's folder must exist (python/langrrt/cli/common.py: output_file, the same words):
/// a mistyped path would otherwise fail after the planning, or name a folder nobody meant.
void checkOutput(const std::string& path, const std::string& flag) {
  if (path.empty()) return;
  const fs::path p(path);
  if (fs::is_directory(p)) throw InputError(flag + ": " + path + " is a folder, expected a file name");
  const fs::path folder = p.parent_path().empty() ? fs::path(".") : p.parent_path();
  if (!fs::is_directory(folder))
    throw InputError(flag + ": " + path + ": " + folder.string() + ": " +
                     (fs::exists(folder) ? "not a folder" : "no such folder") + " (make it first)");
}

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

/// A time budget in seconds: a number that runPlanner's checkSeconds takes, named by its flag.
double parseSeconds(const std::string& flag, const std::string& v) {
  size_t used = 0;
  double x = 0;
  try {
    x = std::stod(v, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != v.size()) throw InputError(flag + ": expected a number of seconds, got '" + v + "'");
  try {
    langrrt::checkSeconds(x);
  } catch (const InputError& e) {
    throw InputError(flag + ": " + std::string(e.what()).substr(std::string("seconds: ").size()));
  }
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
    } else if (f == "--episodes") {
      a.episodes = value();
    } else if (f == "--model") {
      a.model = value();
    } else if (f == "--planner") {
      a.planner = value();
      if (a.planner != "model" && a.planner != "rrt" && a.planner != "oracle")
        throw InputError("--planner: expected model, rrt or oracle, got '" + a.planner + "'");
    } else if (f == "--nodes") {
      a.nodes = static_cast<int>(parseInt(f, value(), 1, langrrt::kMostNodes));
    } else if (f == "--seconds") {
      a.seconds = parseSeconds(f, value());
    } else if (f == "--seed") {
      a.seed = parseInt(f, value(), 0, (1LL << 62));
    } else if (f == "--json") {
      a.json = true;
    } else if (f == "--out") {
      a.out = value();
    } else if (f == "--render") {
      a.render = value();
    } else if (f == "--tree") {
      a.tree = value();
      if (a.tree.empty()) throw InputError("--tree: expected an s-expression such as (grab (red ball)) (langrrt parse)");
    } else {
      throw InputError("unknown argument '" + f + "' (see --help)");
    }
  }
  if (a.episode.empty() == a.episodes.empty()) throw InputError("--episode or --episodes: give one");
  if (!a.episodes.empty() && (!a.out.empty() || !a.render.empty()))
    throw InputError("--episodes: --out and --render take one episode (--episode)");
  if (a.planner == "model" && a.model.empty())
    throw InputError("--model: required (a model folder, or an export folder: langrrt export)");
  if (a.planner != "model" && !a.model.empty()) throw InputError("--model: --planner " + a.planner + " takes no model");
  checkOutput(a.out, "--out");  // before anything is read or planned: nothing is written when one fails
  checkOutput(a.render, "--render");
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

Json loadEpisode(const std::string& path, bool needs_tree) {
  const Json ep = langrrt::readJsonFile(path, "cannot read the episode file");
  if (!ep.is_object()) throw InputError(path + ": expected a JSON object at the top level");
  if (!ep.contains("map")) throw InputError(path + ": map: missing field");
  if (ep.contains("version") && ep["version"] != kEpisodeVersion)
    throw InputError(path + ": version: unsupported episode version " + ep["version"].dump());
  if (needs_tree && (!ep.contains("tree") || !ep["tree"].is_string() || ep["tree"].get<std::string>().empty()))
    throw InputError(path + ": tree: the planner needs an episode with a command tree, or --tree");
  return ep;
}

/// SHA-256 of a file's bytes, as hex (OpenSSL's): the export records its weights' digest
/// (python/langrrt/models/export.py: model_digest), so a stale export is refused.
std::string sha256File(const fs::path& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError(path.string() + ": cannot read");
  std::unique_ptr<EVP_MD_CTX, decltype(&EVP_MD_CTX_free)> ctx(EVP_MD_CTX_new(), &EVP_MD_CTX_free);
  if (!ctx || EVP_DigestInit_ex(ctx.get(), EVP_sha256(), nullptr) != 1) throw std::runtime_error("sha256: OpenSSL failed");
  std::vector<char> block(1 << 20);
  while (f) {
    f.read(block.data(), static_cast<std::streamsize>(block.size()));
    if (f.gcount() > 0) EVP_DigestUpdate(ctx.get(), block.data(), static_cast<size_t>(f.gcount()));
  }
  if (f.bad()) throw InputError(path.string() + ": cannot read");
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int n = 0;
  EVP_DigestFinal_ex(ctx.get(), digest, &n);
  char hex[2 * EVP_MAX_MD_SIZE + 1];
  for (unsigned int i = 0; i < n; ++i) std::snprintf(hex + 2 * i, 3, "%02x", digest[i]);
  return std::string(hex, 2 * n);
}

/// The export folder `--model` names: the folder itself when it holds a manifest.json (an export
/// folder), else its torchscript/ export (a model folder, as `langrrt plan --model` takes), which
/// must have been written from that folder's very weights. InputError naming the model otherwise.
std::string exportFolder(const std::string& model) {
  const fs::path dir(model);
  if (!fs::is_directory(dir)) throw InputError("model: " + model + ": no such directory");
  if (fs::exists(dir / "manifest.json")) return model;
  if (!fs::exists(dir / "model.pt"))
    throw InputError("model: " + model + ": no model.pt or manifest.json (expected a model folder or an export folder)");
  const fs::path exp = dir / "torchscript";
  const std::string rerun = " (run: langrrt export --model " + model + ")";
  if (!fs::exists(exp / "manifest.json")) throw InputError("model: " + model + ": no export in torchscript/" + rerun);
  Json m;
  try {
    m = langrrt::readJsonFile((exp / "manifest.json").string(), "missing");
  } catch (const InputError&) {
    return exp.string();  // the Lexicon names what is wrong with the manifest
  }
  if (!m.is_object() || !m.contains("source_sha256") || !m["source_sha256"].is_string() ||
      m["source_sha256"].get<std::string>() != sha256File(dir / "model.pt"))
    throw InputError("model: " + model + ": the export in torchscript/ is not of these weights" + rerun);
  return exp.string();
}

/// This process's peak resident memory so far in MB (Linux: VmHWM, the high-water mark of its own
/// address space, which exec starts afresh), or -1 where it cannot be read.
double peakMemoryMb() {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::round(std::stod(line.substr(6)) / 1024.0 * 10.0) / 10.0;
  return -1.0;
}

/// What the result line says of a search the node budget did not end (python/langrrt/cli/plan.py:
/// STOP_NOTES, the same words).
const char* stopNote(const std::string& stopped_by) {
  if (stopped_by == "seconds") return " (the time budget ran out first)";
  if (stopped_by == "iterations") return " (the iteration cap ended it: most moves were invalid)";
  if (stopped_by == "solved") return " (stopped early: the command completed)";
  return "";
}

/// One episode planned with a loaded lexicon (null: a baseline, --planner rrt or oracle): its
/// result (the fields of langrrt plan --json), and the text line, the --out file and the
/// --render picture where asked.
void planEpisode(const Args& a, const std::string& path, const Json& ep,
                 const std::shared_ptr<langrrt::Lexicon>& lexicon) {
  std::unique_ptr<langrrt::World> world;
  std::unique_ptr<langrrt::Oracle> oracle;
  const std::string tree = a.tree.empty() ? ep["tree"].get<std::string>() : a.tree;
  const std::string where = a.tree.empty() ? path : "--tree";  // whose tree a bad one is
  try {
    world = std::make_unique<langrrt::World>(langrrt::World::fromJson(ep["map"], "map"));
  } catch (const InputError& e) {
    throw InputError(path + ": " + e.what());
  }
  try {
    oracle = std::make_unique<langrrt::Oracle>(*world, tree, world->initialState());
  } catch (const InputError& e) {
    throw InputError(where + ": " + e.what());
  }
  std::unique_ptr<langrrt::Guide> guide;
  try {
    if (lexicon) guide = std::make_unique<langrrt::TorchGuide>(lexicon, *world, tree);
    else if (a.planner == "oracle") guide = std::make_unique<langrrt::OracleGuide>(*oracle);
    else guide = std::make_unique<langrrt::NullGuide>();
  } catch (const InputError& e) {
    throw InputError(path + ": " + e.what());
  }
  langrrt::PlanRequest req;
  req.nodes = a.nodes;
  req.seconds = a.seconds;
  req.seed = static_cast<std::uint64_t>(a.seed);
  const langrrt::PlanOutcome o = langrrt::runPlanner(*world, *guide, oracle.get(), oracle->clauseCount(), req);

  static const char* g[] = {"keep", "open", "close"};
  Json r;
  r["success"] = o.success;
  r["nodes"] = o.nodes;
  r["iterations"] = o.iterations;
  r["seconds"] = std::round(o.seconds * 1e4) / 1e4;
  r["stopped_by"] = o.stopped_by;
  r["stop_prob"] = o.stop_prob;
  r["path"] = Json::array();
  for (const auto& s : o.states) r["path"].push_back({s.robot.pose.x, s.robot.pose.y, s.robot.pose.theta, s.robot.opening});
  r["moves"] = Json::array();
  for (const auto& m : o.moves) r["moves"].push_back({m.forward, m.lateral, m.turn, g[static_cast<int>(m.gripper)]});
  r["final_state"] = world->stateToJson(o.states.back());
  r["states"] = Json::array();  // the path's world states: what langrrt judge and render read
  for (const auto& s : o.states) r["states"].push_back(world->stateToJson(s));
  r["reason"] = o.success ? "" : o.reason;
  r["first_success_nodes"] = o.first_success_nodes ? Json(*o.first_success_nodes) : Json(nullptr);
  r["episode"] = path;
  const std::string planner = !lexicon ? a.planner : lexicon->compositional() ? "ours" : "bow";
  r["planner"] = planner;
  r["seed"] = a.seed;
  // What was planned: the episode's command and tree, or --tree's tree (no command: none was parsed).
  r["command"] = a.tree.empty() && ep.contains("command") ? ep["command"] : Json(nullptr);
  r["tree"] = tree;
  r["guide"] = lexicon ? Json("torchscript") : Json(nullptr);
  if (lexicon) r["model"] = a.model;  // (the baselines' lines have none, as langrrt plan's)
  r["peak_memory_mb"] = peakMemoryMb();  // (langrrt-plan's own: the process, loading included)

  std::string rendered;  // the picture's size, where one is drawn
  if (!a.render.empty()) {
    std::vector<langrrt::Overlay> overlays;
    for (const auto& e : o.tree) overlays.push_back({{{e[0], e[1]}, {e[2], e[3]}}, {120, 160, 200}, 0.012});
    langrrt::Overlay line{{}, {20, 20, 160}, 0.03};
    for (const auto& s : o.states) line.points.push_back({s.robot.pose.x, s.robot.pose.y});
    overlays.push_back(line);
    langrrt::Image image = langrrt::renderMap(*world, world->initialState(), 80.0, overlays);
    writePng(a.render, image);
    r["render"] = a.render;
    rendered = std::to_string(image.width) + "x" + std::to_string(image.height);
  }
  if (!a.out.empty())
    writeAtomic(a.out, [&](const std::string& tmp) {
      std::ofstream f(tmp);
      f << r.dump(1) << "\n";
      if (!f) throw InputError(a.out + ": cannot write");
    });
  if (a.json) {
    std::cout << r.dump() << "\n";
  } else {
    // The same lines as langrrt plan's (python/langrrt/cli/plan.py: format_plan, command_lines).
    const size_t n = o.moves.size();
    const std::string moves = std::to_string(n) + (n == 1 ? " move" : " moves");
    char head[192], stop[32];
    std::snprintf(head, sizeof head, "%s: %s; %d nodes in %.3f s%s; ", planner.c_str(),
                  o.success ? "satisfied" : "not satisfied", o.nodes, o.seconds, stopNote(o.stopped_by));
    std::snprintf(stop, sizeof stop, "%.2f", o.stop_prob);
    // Plain RRT has no stop probability: it returns the path to the first node it built.
    const std::string text = std::string(head) + (a.planner == "rrt" ? "plain RRT has no stop, so the path to its first node: " + moves
                                                                     : "path of " + moves + "; stop probability " + stop);
    if (a.episodes.empty()) {
      if (r["command"].is_string()) std::cout << "command: " << r["command"].get<std::string>() << " \u2192 " << tree << "\n";
      else std::cout << "tree: " << tree << (a.tree.empty() ? " (the episode's, with no command)" : " (given by --tree)") << "\n";
      std::cout << text << "\n";
    } else {
      std::cout << path << " " << tree << ": " << text << "\n";
    }
    if (!o.success && !o.reason.empty()) std::cout << "why: " << o.reason << "\n";
    if (!rendered.empty()) std::cout << "wrote " << a.render << " (" << rendered << ")\n";
  }
  std::cout.flush();
}

/// The episode files --episodes names: every *.json in the folder, by name.
std::vector<std::string> episodeFiles(const std::string& dir) {
  if (!fs::is_directory(dir)) throw InputError("--episodes: " + dir + ": no such directory");
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && e.path().extension() == ".json") files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  if (files.empty()) throw InputError("--episodes: " + dir + ": no episode files (*.json)");
  return files;
}

int run(const Args& a) {
  const std::string exported = a.planner == "model" ? exportFolder(a.model) : "";  // the model's faults first
  const std::vector<std::string> files = a.episodes.empty() ? std::vector<std::string>{a.episode} : episodeFiles(a.episodes);
  std::vector<Json> episodes;  // every file read and checked before anything is planned
  for (const std::string& f : files) episodes.push_back(loadEpisode(f, a.tree.empty()));
  std::shared_ptr<langrrt::Lexicon> lexicon;  // loaded once for them all
  if (!exported.empty()) lexicon = std::make_shared<langrrt::Lexicon>(exported);
  if (lexicon && files.size() > 1)  // every command composed (its word modules loaded) before anything is planned
    for (size_t i = 0; i < files.size(); ++i) {
      try {
        const langrrt::World world = langrrt::World::fromJson(episodes[i]["map"], "map");
        langrrt::TorchGuide check(lexicon, world, a.tree.empty() ? episodes[i]["tree"].get<std::string>() : a.tree);
      } catch (const InputError& e) {
        throw InputError(files[i] + ": " + e.what());
      }
    }
  for (size_t i = 0; i < files.size(); ++i) planEpisode(a, files[i], episodes[i], lexicon);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const Args a = parseArgs(argc, argv);
    at::set_num_threads(1);  // one core: batch-1 inference gains nothing from more
    // The modules' graphs run as scripted, not optimised on their first call: the optimisation
    // (tens of milliseconds of start-up for a run that calls each method a few hundred times)
    // changes no arithmetic here (no fuser runs on CPU), so the trees are the same.
    torch::jit::setGraphExecutorOptimize(false);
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
