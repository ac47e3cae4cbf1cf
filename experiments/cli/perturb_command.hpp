#pragma once
// `nscd perturb`: a perturbed copy of an FCLIB problem (friction scaled, data noised),
// for the hard-problem corpus (data/corpus/README.md).
namespace nscd {
int perturb_command(int argc, char** argv);
}
