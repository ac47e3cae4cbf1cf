#pragma once
// `nscd bench-step`: seconds per particle per step of the engine, by phase.
namespace nscd {
int bench_step_command(int argc, char** argv);
}
