#include "heed/cli/cli.h"

int main(int argc, char** argv) { return heed::cli::RunCli(argc, argv); }
