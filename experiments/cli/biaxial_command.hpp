#pragma once

namespace nscd {

// `nscd biaxial --preset P --eta E [--seed S] [--solver NAME --tol T] [--config F] [--set k=v] --out DIR [--resume]`
// (the driver: experiments/granular/biaxial.hpp).
int biaxial_command(int argc, char** argv);

}  // namespace nscd
