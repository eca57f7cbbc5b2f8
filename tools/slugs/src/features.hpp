// Shared context of a run and the entry points of the optional features, one file each:
// winning_region.cpp, json_summary.cpp, symbolic_strategy.cpp, explicit_strategy.cpp,
// counterstrategy.cpp.
#pragma once
#include "gr1.hpp"
#include "limits.hpp"
#include "parser.hpp"

#include <chrono>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

struct Options {
    std::string input, outputFile;
    bool robotics = false;
    std::string winningRegionFile, symbolicStrategyFile;
    bool explicitStrategy = false, jsonOutput = false, counterStrategy = false;
    bool jsonSummary = false;
    long explicitStateLimit = 1000000;
};

// Wall and CPU seconds of each phase (CPU time is what a loaded machine distorts least).
struct Phases {
    std::vector<std::pair<std::string, double>> seconds, cpu;
    std::chrono::steady_clock::time_point mark = std::chrono::steady_clock::now();
    double cpuMark = cpuSeconds();
    void lap(const std::string &name) {
        auto now = std::chrono::steady_clock::now();
        double c = cpuSeconds();
        seconds.emplace_back(name, std::chrono::duration<double>(now - mark).count());
        cpu.emplace_back(name, c - cpuMark);
        mark = now;
        cpuMark = c;
    }
};

struct Run {
    const Options &opt;
    const Spec &spec;
    GR1Game &game;
    BF W;
    bool realizable = false;
    Phases phases;
    bool reorder = false;
    std::chrono::steady_clock::time_point start;
};

// Output paths checked before the solve (outputs.cpp); throws std::runtime_error("Error: ...").
void checkOutputs(const Options &opt);
// An output file (or stdout for "" and "-"): a regular file is written to a temporary file
// beside it and renamed into place by commit(), which checks every write; without commit()
// the temporary file is removed and the target left as it was.
class OutputFile {
public:
    explicit OutputFile(const std::string &path);
    ~OutputFile();
    OutputFile(const OutputFile &) = delete;
    OutputFile &operator=(const OutputFile &) = delete;
    std::FILE *get() const { return f_; }
    void commit(const std::string &what);
private:
    std::string path_, tmp_;
    std::FILE *f_ = nullptr;
};
// Flushes stdout; throws when anything written to it was lost.
void checkStdout(const char *what);

void writeWinningRegion(const Run &run, const std::string &path);
void writeSymbolicStrategy(const Run &run, const std::string &path);
void writeExplicitStrategy(const Run &run, std::FILE *out);
void writeCounterStrategy(const Run &run, std::FILE *out);
void printJsonSummary(const Run &run, std::FILE *out);
// Constraint "every integer variable inside its declared range" over unprimed bits
// (true when the spec has no `## Variable limits` comments).
BF validRange(const Spec &spec);
