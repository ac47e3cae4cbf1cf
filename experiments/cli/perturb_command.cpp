// nscd perturb IN.hdf5 --out OUT.hdf5 [--mu-scale S] [--noise E] [--noise-seed K]
//
// Writes a perturbed copy of a problem: every mu_i multiplied by S, and the data
// multiplied entrywise by (1 + E xi) with xi uniform in [-1, 1) from a fixed generator
// seeded by K (splitmix64, the same numbers on every platform): q for a local problem,
// f and w for a global one. W, M and H are unchanged. The copy has no /solution (the
// original's reference no longer solves it); its /guesses/1 is the original's reference
// r (or the original's first guess, else r = 0) with u (and v) recomputed for the new
// data: the nearby problem's solution as a warm start.

#include "experiments/cli/perturb_command.hpp"

#include "experiments/cli/cli.hpp"
#include "formulation/delassus.hpp"
#include "formulation/fclib.hpp"

#include <cstdint>
#include <iostream>
#include <sstream>

namespace nscd {

namespace {

// The perturbation without options: the problem as it is (friction unscaled, no noise).
struct Perturbation {
  double mu_scale = 1.0;
  double noise = 0.0;
  int seed = 1;
};

using cli::number;

// The help quotes Perturbation's defaults.
const std::vector<cli::OptionSpec>& perturb_options() {
  static const std::vector<cli::OptionSpec> specs = [] {
    const Perturbation d;
    return std::vector<cli::OptionSpec>{
        {"out", true, "the perturbed problem (FCLIB, written atomically)", "FILE.hdf5"},
        {"mu-scale", true, "factor on every friction coefficient (default " + number(d.mu_scale) + ")", "S"},
        {"noise", true, "relative noise on q (local) or f and w (global), in [0, 1) (default " + number(d.noise) + ")", "E"},
        {"noise-seed", true, "seed of the noise (default " + std::to_string(d.seed) + ")", "K"},
        {"help", false, "show this help"},
    };
  }();
  return specs;
}

// splitmix64 (Steele, Lea, Flood 2014): a fixed sequence, unlike std:: distributions.
struct SplitMix64 {
  std::uint64_t state;
  std::uint64_t next() {
    std::uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  double symmetric() { return 2.0 * static_cast<double>(next() >> 11) * 0x1.0p-53 - 1.0; }  // [-1, 1)
};

void add_noise(Vector& x, double relative, SplitMix64& random) {
  for (Eigen::Index i = 0; i < x.size(); ++i) x[i] *= 1.0 + relative * random.symmetric();
}

}  // namespace

int perturb_command(int argc, char** argv) {
  cli::Arguments args(argc, argv, 2, perturb_options());
  if (args.has("help")) {
    std::cout << "usage: nscd perturb PROBLEM.hdf5 --out FILE.hdf5 [options]\n\n"
                 "Writes a perturbed copy of an FCLIB problem: friction scaled by --mu-scale, q (local)\n"
                 "or f and w (global) multiplied entrywise by 1 + E xi, xi uniform in [-1, 1) from a\n"
                 "fixed generator seeded by --noise-seed. No /solution; /guesses/1 is the original's\n"
                 "reference r (else its first guess, else 0) with u and v recomputed.\n\noptions:\n"
              << cli::help_text(perturb_options());
    return 0;
  }
  if (args.positional().size() != 1)
    throw cli::UsageError("perturb needs exactly one problem file (got " + std::to_string(args.positional().size()) + ")");
  if (!args.has("out")) throw cli::UsageError("option --out is required");
  const std::string path = args.positional()[0], out = args.text("out", "");
  const Perturbation d;
  const double mu_scale = args.real("mu-scale", d.mu_scale);
  if (!(mu_scale >= 0.0)) throw cli::UsageError("option --mu-scale: must be >= 0");
  const double noise = args.real("noise", d.noise);
  if (!(noise >= 0.0 && noise < 1.0)) throw cli::UsageError("option --noise: must be in [0, 1)");
  const int seed = args.integer("noise-seed", d.seed, 0);
  cli::check_writable(out, "out");

  FclibFile file;
  cli::guard_hdf5_read(path, [&] { file = read_fclib(path); });
  Vector r = Vector::Zero(file.kind == FclibKind::global ? file.global.size() : file.local.size());
  std::string origin = "r = 0";
  if (file.solution && file.solution->r.size() == r.size()) {
    r = file.solution->r;
    origin = "the original's /solution r";
  } else if (!file.guesses.empty() && file.guesses.front().r.size() == r.size()) {
    r = file.guesses.front().r;
    origin = "the original's /guesses/1 r";
  }
  SplitMix64 random{static_cast<std::uint64_t>(seed)};
  std::ostringstream what;
  what.precision(17);
  what << " [perturbed copy: mu x " << mu_scale << ", relative noise " << noise << " (seed " << seed << ") on "
       << (file.kind == FclibKind::global ? "f and w" : "q") << "; /guesses/1: " << origin << "]";
  Solution guess;
  guess.r = r;
  if (file.kind == FclibKind::global) {
    GlobalProblem& g = file.global;
    g.mu *= mu_scale;
    add_noise(g.f, noise, random);
    add_noise(g.w, noise, random);
    g.info.description += what.str();
    DelassusAssembler assembler;
    if (!assembler.factorize(g.M)) throw FclibError(path + ": M cannot be factorised: " + assembler.message());
    guess.v = assembler.velocity(g.H, g.f, r);
    guess.u = g.H.transpose() * guess.v + g.w;
  } else {
    LocalProblem& l = file.local;
    l.mu *= mu_scale;
    add_noise(l.q, noise, random);
    l.info.description += what.str();
    guess.u = l.W * r + l.q;
  }
  file.solution.reset();
  file.guesses.assign(1, std::move(guess));
  write_fclib(out, file);
  std::cout << "nscd perturb: " << out << " (" << file.contacts() << " contacts)" << what.str() << std::endl;
  return 0;
}

}  // namespace nscd
