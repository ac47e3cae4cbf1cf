#pragma once
// `nscd stress`: every backend on families of hard hand-made local problems
// (mass ratios, friction, redundancy, scales, degeneracies, huge q).
namespace nscd {
int stress_command(int argc, char** argv);
}
