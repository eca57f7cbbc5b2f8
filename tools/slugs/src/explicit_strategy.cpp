#include "features.hpp"
void writeExplicitStrategy(const Run &, std::FILE *) {}
