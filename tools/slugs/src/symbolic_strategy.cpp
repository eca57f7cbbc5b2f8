#include "features.hpp"
void writeSymbolicStrategy(const Run &, const std::string &) {}
