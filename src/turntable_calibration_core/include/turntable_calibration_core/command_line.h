// The command line of the suite's tools (boost::program_options): one parse, one error style.
//
// A bad flag or value prints "<tool>: <what> (try --help)" on stderr and exits with 2; --help
// (every tool defines "help,h") prints the options on stdout and exits with 0. Everything else is
// the tool's own: what it requires, how it checks the values it was given.
#pragma once

#include <boost/program_options.hpp>

#include <cstdlib>
#include <iostream>

namespace turntable_calibration {

inline boost::program_options::variables_map parseCommandLine(
    const char* tool, const boost::program_options::options_description& options, int argc, char** argv,
    const boost::program_options::positional_options_description* positional = nullptr) {
  namespace po = boost::program_options;
  po::variables_map vm;
  try {
    po::command_line_parser parser(argc, argv);
    parser.options(options);
    if (positional) parser.positional(*positional);
    po::store(parser.run(), vm);
    po::notify(vm);
  } catch (const po::error& e) {
    std::cerr << tool << ": " << e.what() << " (try --help)\n";
    std::exit(2);
  }
  if (vm.count("help")) {
    std::cout << options << "\n";
    std::exit(0);
  }
  return vm;
}

}  // namespace turntable_calibration
