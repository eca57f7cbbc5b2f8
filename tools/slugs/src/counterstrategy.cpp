#include "features.hpp"
void writeCounterStrategy(const Run &, std::FILE *) {}
