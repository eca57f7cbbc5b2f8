// slugs-compatible GR(1) synthesis tool on BuDDy.
//   slugs [options] spec.slugsin [output file]
// Prints `RESULT: Specification is realizable.` / `... unrealizable.` on stderr and exits 0
// either way (1 on an error); see --help for the options.
#include "bddwrap.hpp"
#include "exitcodes.hpp"
#include "features.hpp"
#include "gr1.hpp"
#include "limits.hpp"
#include "parser.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <algorithm>
#include <cstring>
#include <stdexcept>
#include <string>

namespace {

const char *kUsage =
    "Usage: slugs [options] spec.slugsin [output file]\n"
    "Semantics and outputs (upstream-compatible):\n"
    "  --sysInitRoboticsSemantics  every state in ENV_INIT & SYS_INIT must be winning\n"
    "  --explicitStrategy          explicit (Mealy) strategy to the output file or stdout\n"
    "  --jsonOutput                  ... in JSON\n"
    "  --symbolicStrategy FILE     strategy BDD as DDDMP text\n"
    "  --counterStrategy           explicit environment counter-play when unrealizable\n"
    "  --fixedPointRecycling       accepted; recycling is on by default\n"
    "Native extensions:\n"
    "  --winning-region FILE       winning region W (unprimed variables) as DDDMP text\n"
    "  --json                      one-line JSON summary on stdout\n"
    "  --distinctExitCodes         exit 10 realizable, 20 unrealizable, 1 error,\n"
    "                              3 time limit, 4 memory limit\n"
    "  --timeLimit SECONDS         stop with a message after SECONDS wall-clock time\n"
    "  --progress                  progress lines on stderr (phases, fixpoint rounds)\n"
    "  --memoryLimit MB            stop with a message beyond MB of memory\n"
    "  --explicitStateLimit N      refuse explicit strategies with more than N states\n"
    "  --verdictOnly               stop the fixpoint once the verdict is known (unrealizable:\n"
    "                              the initial condition fails on a superset of W); --json\n"
    "                              then reports the winning counts as null. The default when\n"
    "                              no output needs W (no --json, --winning-region,\n"
    "                              --counterStrategy)\n"
    "  --fullFixpoint              always compute W to the end (no verdict-only stop)\n"
    "Tuning (for benchmarks):\n"
    "  --noRecycling --frontier --jacobi\n"
    "  --monolithic (one BDD per transition relation; default: the TRANS lines kept as\n"
    "  clusters of at most --clusterNodes N nodes, default 2000, with early quantification;\n"
    "  --sharedClusterNodes N, default 20000, for ENV_TRANS when a primed input occurs in\n"
    "  most of its lines, 0: --clusterNodes there too, as when only --clusterNodes is given)\n"
    "  --earlyTermination (W is then only an over-approximation when unrealizable)\n"
    "  --staticOrder / --noReorder (no dynamic reordering; default: sifting with each v/v'\n"
    "  pair kept adjacent) --reorderFirst NODES --reorderShare FRACTION --reorderVerbose\n"
    "  --wallClockCap (the reordering time cap on wall seconds; default: estimated from the\n"
    "  work done, so that a run does not depend on the machine's load)\n"
    "  --nodes N --cacheRatio N --maxIncrease N\n"
    "  --minFreeNodes PERCENT --growTo NODES (eager table growth, 0: off)\n";

[[noreturn]] void usageError(const std::string &msg) {
    std::fprintf(stderr, "Error: %s\n%s", msg.c_str(), kUsage);
    std::exit(EXIT_ERROR);
}

long parseNumber(const std::string &opt, const char *s) {
    char *e = nullptr;
    double v = std::strtod(s, &e);
    // finite, not negative, and within a long (nan, inf and 1e300 would overflow the cast)
    if (!*s || *e || !std::isfinite(v) || v < 0 || v > 1e15)
        usageError("option " + opt + " needs a non-negative number up to 10^15, got '" + s + "'");
    return static_cast<long>(v);
}

double parseFraction(const std::string &opt, const char *s) {
    char *e = nullptr;
    double v = std::strtod(s, &e);
    if (!*s || *e || !std::isfinite(v) || v < 0 || v > 1) usageError("option " + opt + " needs a number between 0 and 1, got '" + s + "'");
    return v;
}

}  // namespace

int main(int argc, char **argv) {
    Options opt;
    GR1Options gopt;
    BddSettings bs;
    Limits lim;
    std::vector<std::string> positional;
    bool nodesGiven = false, cacheGiven = false, firstGiven = false, progress = false;
    bool clusterGiven = false, sharedGiven = false;
    bool verdictOnly = false, fullFixpoint = false;
    for (int i = 1; i < argc; ++i) {
        std::string a = argv[i];
        auto value = [&]() -> const char * {
            if (i + 1 >= argc) usageError("option " + a + " needs an argument");
            return argv[++i];
        };
        if (a == "--help" || a == "-h") {
            std::fputs(kUsage, stdout);
            return EXIT_OK;
        } else if (a == "--sysInitRoboticsSemantics") opt.robotics = true;
        else if (a == "--explicitStrategy") opt.explicitStrategy = true;
        else if (a == "--jsonOutput") opt.jsonOutput = true;
        else if (a == "--symbolicStrategy") opt.symbolicStrategyFile = value();
        else if (a == "--counterStrategy") opt.counterStrategy = true;
        else if (a == "--fixedPointRecycling") gopt.recycling = true;
        else if (a == "--winning-region" || a == "--winningRegion") opt.winningRegionFile = value();
        else if (a == "--json") opt.jsonSummary = true;
        else if (a == "--distinctExitCodes") lim.distinctExitCodes = true;
        else if (a == "--timeLimit") {
            const char *v = value();
            char *e = nullptr;
            lim.timeSeconds = std::strtod(v, &e);
            if (!*v || *e || !std::isfinite(lim.timeSeconds) || lim.timeSeconds <= 0)
                usageError("option --timeLimit needs a positive number of seconds (leave it out for no limit)");
        } else if (a == "--memoryLimit") lim.memoryMB = parseNumber(a, value());
        else if (a == "--explicitStateLimit") opt.explicitStateLimit = parseNumber(a, value());
        else if (a == "--noRecycling") gopt.recycling = false;
        else if (a == "--noFrontier") gopt.frontier = false;
        else if (a == "--frontier") gopt.frontier = true;
        else if (a == "--jacobi") gopt.gaussSeidel = false;
        else if (a == "--partitioned") gopt.partitioned = true;
        else if (a == "--monolithic") gopt.partitioned = false;
        else if (a == "--progress") progress = true;
        else if (a == "--clusterNodes") {
            gopt.clusterNodes = parseNumber(a, value());
            clusterGiven = true;
        } else if (a == "--sharedClusterNodes") {
            gopt.sharedClusterNodes = parseNumber(a, value());
            sharedGiven = true;
        }
        else if (a == "--earlyTermination") gopt.earlyTermination = true;
        else if (a == "--verdictOnly") verdictOnly = true;
        else if (a == "--fullFixpoint") fullFixpoint = true;
        else if (a == "--reorder") bs.reorder = true;
        else if (a == "--wallClockCap") bs.wallClockCap = true;
        else if (a == "--noReorder" || a == "--staticOrder") bs.reorder = false;
        else if (a == "--reorderFirst") {
            bs.reorderFirst = static_cast<int>(parseNumber(a, value()));
            firstGiven = true;
        }
        else if (a == "--reorderShare") bs.reorderShare = parseFraction(a, value());
        else if (a == "--reorderVerbose") bs.reorderVerbose = true;
        else if (a == "--reorderMethod") {
            std::string m = value();
            if (m == "sift") bs.reorderMethod = BDD_REORDER_SIFT;
            else if (m == "siftite") bs.reorderMethod = BDD_REORDER_SIFTITE;
            else if (m == "win2ite") bs.reorderMethod = BDD_REORDER_WIN2ITE;
            else if (m == "win3ite") bs.reorderMethod = BDD_REORDER_WIN3ITE;
            else usageError("option --reorderMethod needs sift, siftite, win2ite or win3ite");
        }
        else if (a == "--nodes") {
            bs.initialNodes = static_cast<int>(parseNumber(a, value()));
            nodesGiven = true;
        }
        else if (a == "--cacheMin") {
            bs.cacheMin = static_cast<int>(parseNumber(a, value()));
            cacheGiven = true;
        }
        else if (a == "--cacheRatio") bs.cacheRatio = static_cast<int>(parseNumber(a, value()));
        else if (a == "--growTo") bs.growTo = parseNumber(a, value());
        else if (a == "--minFreeNodes") bs.minFreeNodes = static_cast<int>(parseNumber(a, value()));
        else if (a == "--maxIncrease") bs.maxIncrease = static_cast<int>(parseNumber(a, value()));
        else if (a.size() > 1 && a[0] == '-' && a != "-") usageError("unknown option '" + a + "'");
        else positional.push_back(a);
    }
    // A budget given alone holds for both relations (a benchmark's --clusterNodes column).
    if (clusterGiven && !sharedGiven) gopt.sharedClusterNodes = 0;
    if (positional.empty()) usageError("no input file given");
    if (positional.size() > 2) usageError("too many file arguments");
    opt.input = positional[0];
    if (positional.size() == 2) opt.outputFile = positional[1];
    gopt.robotics = opt.robotics;
    // Verdict-only stop (docs/native-solver.md, "Verdict-only stop"): every Z iterate contains
    // W, so an initial condition failing on one fails on W.  Only where no output needs W.
    bool needW = !opt.winningRegionFile.empty() || opt.counterStrategy;
    if (verdictOnly && needW)
        usageError("--verdictOnly cannot be combined with --winning-region or --counterStrategy "
                   "(they need the whole winning region)");
    if (verdictOnly && fullFixpoint) usageError("--verdictOnly and --fullFixpoint exclude each other");
    gopt.verdictOnly = verdictOnly || (!fullFixpoint && !needW && !opt.jsonSummary);
    installLimits(lim);
    if (lim.memoryMB > 0) {
        bs.maxNodes = maxNodesForMemory(lim.memoryMB);
        if (bs.initialNodes > bs.maxNodes) bs.initialNodes = static_cast<int>(bs.maxNodes);
    }

    auto start = std::chrono::steady_clock::now();
    Phases phases;
    try {
        checkOutputs(opt);
        Spec spec = parseSlugsin(opt.input);
        phases.lap("parse");
        if (progress)
            std::fprintf(stderr, "progress: parsed %zu formula nodes; %.1f s\n", spec.nodes.size(),
                         phases.seconds.back().second);
        long formulaNodes = static_cast<long>(spec.nodes.size());
        long firstLive = 0;
        if (!cacheGiven) {
            // Operator caches: BuDDy's follow the node table (one entry per cacheRatio
            // nodes); a minimum sized by the input keeps them warm while the table is small.
            // Big inputs (the compiled surveillance games) get 2 entries per formula node,
            // up to 16 M: their fixpoint rounds repeat most of the previous round's
            // subproblems, which only a cache of that size still holds (the time of the
            // 128 x 128 stand-in halves from 2 M to 16 M entries; at block 2, 2 entries per
            // node solve as fast as 4 in 450 MB instead of 790; docs/native-solver.md).
            long small = std::max(1L << 14, std::min(32 * formulaNodes, 1L << 18));
            long big = std::min(2 * formulaNodes, 1L << 24);
            long c = std::max(small, big);
            // BuDDy keeps six caches of 24-byte entries: at most a quarter of a memory limit.
            if (lim.memoryMB > 0) c = std::min(c, std::max(1L << 14, lim.memoryMB * (1L << 20) / 4 / 144));
            bs.cacheMin = static_cast<int>(c);
        }
        if (!nodesGiven && bs.reorder) {
            // BuDDy's first automatic reordering comes when a garbage collection leaves as
            // many live nodes as the initial table holds: at 16 K nodes, or twice the
            // input's formula nodes for big inputs (BDDs that stay within a small multiple of
            // the spec's own size need no reordering, and sifting them is not free).
            bs.initialNodes = firstGiven ? bs.reorderFirst
                                         : static_cast<int>(std::max(static_cast<long>(bs.reorderFirst), 2 * formulaNodes));
        }
        if (!nodesGiven && bs.reorder && !firstGiven && 2 * formulaNodes > bs.reorderFirst) {
            // Big inputs: the static configuration's table (warm caches), and the first
            // reordering only once the live nodes exceed four times the formula nodes.
            firstLive = 4 * formulaNodes;
        }
        if (!nodesGiven && (!bs.reorder || firstLive > 0)) {
            // Size the node table by the input: a big table costs about 0.05 s per million
            // nodes to set up, and small tables thrash the operator caches on big games.
            long want = 64L * formulaNodes;
            bs.initialNodes = static_cast<int>(std::max(1L << 16, std::min(want, static_cast<long>(BddSettings{}.initialNodes))));
        }
        bddStart(2 * spec.vars.numPairs() + 64, bs);
        spec.vars.setupBdd();
        if (bs.reorder) bddEnablePairReordering(spec.vars.numPairs(), firstLive);
        GR1Game game(spec, gopt);
        game.progress = progress;
        phases.lap("build");
        if (progress)
            std::fprintf(stderr, "progress: built the game's BDDs; %.1f s\n",
                         std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
        Run run{opt, spec, game, BF(), false, phases, bs.reorder, start};
        run.W = game.winningRegion();
        run.phases.lap("fixpoint");
        run.realizable = game.realizable(run.W);
        run.phases.lap("realizability");
        std::fprintf(stderr, "RESULT: Specification is %s.\n", run.realizable ? "realizable" : "unrealizable");
        std::fflush(stderr);
        if (game.stats.stoppedEarly && !game.stats.verdictStop)
            std::fprintf(stderr, "Note: --earlyTermination stopped the fixpoint early; W is over-approximated.\n");

        if (!opt.winningRegionFile.empty()) writeWinningRegion(run, opt.winningRegionFile);
        if (run.realizable && !opt.symbolicStrategyFile.empty()) writeSymbolicStrategy(run, opt.symbolicStrategyFile);
        if (run.realizable && opt.explicitStrategy) {
            OutputFile out(opt.outputFile);
            writeExplicitStrategy(run, out.get());
            out.commit("the explicit strategy");
        }
        if (!run.realizable && opt.counterStrategy) {
            OutputFile out(opt.outputFile);
            writeCounterStrategy(run, out.get());
            out.commit("the counter-strategy");
        }
        run.phases.lap("output");
        if (opt.jsonSummary) printJsonSummary(run, stdout);
        checkStdout("the results");
        int code = lim.distinctExitCodes ? (run.realizable ? EXIT_REALIZABLE : EXIT_UNREALIZABLE) : EXIT_OK;
        std::_Exit(code);  // skip destructors of BDD handles: BuDDy's tables are released by exit
    } catch (const std::exception &e) {
        std::fflush(stdout);
        std::fprintf(stderr, "%s\n", e.what());
        std::fflush(stderr);
        std::_Exit(EXIT_ERROR);
    }
}
