#include "bddwrap.hpp"

#include "limits.hpp"

#include <chrono>
#include <ctime>
#include <cstdio>
#include <cstdlib>

BF makeCube(const std::vector<int> &vars) {
    BF c = BF::t();
    for (auto it = vars.rbegin(); it != vars.rend(); ++it) c &= BF::var(*it);
    return c;
}

static void onBddError(int code) {
    if (code == BDD_MEMORY || code == BDD_NODENUM) limitExceeded(LimitKind::Memory);
    std::fprintf(stderr, "Error: BDD library failure: %s\n", bdd_errstring(code));
    std::fflush(stderr);
    std::exit(1);
}

static long g_growTo = 0;
static int g_minFree = 20;

// Reordering policy.  BuDDy sifts automatically when a garbage collection leaves at least
// `next` live nodes (`next` starts at the initial table size and becomes twice the live
// nodes after each reordering, more when a reordering gained little), aborting the running
// operation and redoing it afterwards.  On top of that, our own threshold `g_next` (see
// onReorder): the garbage-collection hook arms BuDDy's sifting only when the live nodes
// reach it.
namespace {
using Clock = std::chrono::steady_clock;
bool g_reorder = false, g_armed = false, g_verbose = false;
double g_share = 0.5, g_free = 1.0;
Clock::time_point g_start, g_reorderStart;
int g_liveBefore = 0;
long g_next = 0;        // our own threshold (live nodes) on top of BuDDy's
int g_lowStreak = 0;    // reorderings in a row that gained little
double g_lowGain = 0.1;
int g_method = BDD_REORDER_SIFT;
ReorderStats g_stats;
// Work counted without a clock: nodes the operations created (the free nodes each garbage
// collection found used up, plus the table's growth) and live nodes times variable blocks
// over all siftings.
double g_created = 0, g_siftWork = 0;
long g_lastFree = 0;
int g_blocks = 1;

double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// The time cap, counted in work rather than read from a clock, so that a spec gets the same
// reorderings however busy the machine: seconds estimated from the nodes the operations
// created and from the live nodes times blocks that sifting moved, at the rates measured on
// the benchmark families (2-core machine: about 3 M created nodes and 8 M sifted node-blocks
// per second; they vary 2-3x between specs, the cap is a heuristic either way).  With the
// wall clock, a decision taken near the cap's boundary flipped from run to run and the run
// then settled on another order (factory_7x5_4_10errors: 20-141 CPU seconds).
constexpr double kCreatedPerSecond = 3e6, kSiftedPerSecond = 8e6;
double reorderWorkSeconds() { return g_siftWork / kSiftedPerSecond; }
double operationWorkSeconds() { return g_created / kCreatedPerSecond; }
bool g_wallCap = false;  // --wallClockCap: the cap on the clock, as before
bool overCap() {
    if (g_wallCap) return g_stats.seconds > g_free && g_stats.seconds > g_share * since(g_start);
    double r = reorderWorkSeconds();
    return r > g_free && r > g_share * (r + operationWorkSeconds());
}

void onReorder(int pre) {
    if (pre) {
        g_reorderStart = Clock::now();
        g_liveBefore = bdd_getnodenum();
        return;
    }
    double dt = since(g_reorderStart);
    g_stats.seconds += dt;
    g_siftWork += static_cast<double>(g_liveBefore) * g_blocks;
    ++g_stats.count;
    long after = bdd_getnodenum();
    double gain = g_liveBefore > 0 ? 1.0 - static_cast<double>(after) / g_liveBefore : 0;
    // Next threshold, in live nodes (BuDDy's own rule, at least 2x, also holds):
    //  * a reordering that gained little says the order is already good: wait for 8x the
    //    live nodes (64x after two such in a row);
    //  * time cap: while reordering has taken more than its share of the run, wait for 4x
    //    (a reordering costs about linear time in the live nodes, so with geometric
    //    thresholds the total stays proportional to the last one).  The cap slows
    //    reordering down rather than switching it off: with the order frozen, the BDDs of a
    //    badly ordered spec blow up, and the one late reordering on the blown-up BDDs costs
    //    more than all the early ones would have.
    long factor = 0;
    if (gain < g_lowGain) {
        ++g_lowStreak;
        factor = g_lowStreak >= 2 ? 64 : 8;
    } else {
        g_lowStreak = 0;
    }
    if (overCap()) {
        g_stats.capped = true;
        if (factor < 4) factor = 4;
    }
    g_next = after * factor;
    if (g_verbose)
        std::fprintf(stderr, "reorder #%d: %d -> %ld nodes, %.3f s (total %.3f s at %.3f s), next at %ld; created %.0f sift %.0f\n",
                     g_stats.count, g_liveBefore, after, dt, g_stats.seconds, since(g_start), g_next, g_created, g_siftWork);
}
}  // namespace

// Arming changes only BuDDy's reordering method; BuDDy itself blocks reordering while it
// redoes an aborted operation (its reorder-disabled flag, which this code never touches),
// so arming is safe at any point, the garbage-collection hook included.
static void arm(long live) {
    bool want = g_reorder && live >= g_next;
    if (want != g_armed) {
        bdd_autoreorder(want ? g_method : BDD_REORDER_NONE);
        g_armed = want;
    }
}

// Cache ratio deferred while a minimum cache size is larger than table/ratio (set between
// operations only: BuDDy's operations keep pointers into the caches).
static int g_pendingRatio = 0, g_cacheNow = 0;

void bddSafePoint() {
    if (g_reorder && !g_armed) arm(bdd_getnodenum());
    if (g_pendingRatio > 0 && bdd_getallocnum() / g_pendingRatio > g_cacheNow) {
        bdd_setcacheratio(g_pendingRatio);
        g_pendingRatio = 0;
    }
}

const ReorderStats &bddReorderStats() { return g_stats; }

static GcStats g_gc;

const GcStats &bddGcStats() { return g_gc; }

static void onResize(int oldSize, int newSize) { g_lastFree += newSize - oldSize; }

static void onGc(int pre, bddGbcStat *st) {
    if (pre) return;
    g_created += static_cast<double>(g_lastFree);
    g_lastFree = st->freenodes;
    g_gc.count = st->num;
    g_gc.seconds = static_cast<double>(st->sumtime) / CLOCKS_PER_SEC;
    checkMemoryLimit();
    if (g_reorder) arm(st->nodes - st->freenodes);
    if (g_growTo > 0 && st->nodes >= g_growTo - g_growTo / 8) {
        bdd_setminfreenodes(g_minFree);  // large enough: back to the normal growth policy
        g_growTo = 0;
    }
}

void bddStart(int numVars, const BddSettings &s) {
    int nodes = s.initialNodes;
    if (s.maxNodes > 0 && nodes > s.maxNodes / 2) nodes = static_cast<int>(s.maxNodes / 2);
    if (nodes < 1000) nodes = 1000;
    int cache = nodes / (s.cacheRatio > 0 ? s.cacheRatio : 4);
    bool deferRatio = s.cacheMin > cache && s.cacheRatio > 0;
    if (s.cacheMin > cache) cache = s.cacheMin;
    if (cache < 1024) cache = 1024;
    bdd_init(nodes, cache);
    bdd_error_hook(onBddError);
    bdd_gbc_hook(onGc);
    bdd_resize_hook(onResize);
    bdd_reorder_verbose(0);
    if (deferRatio) {
        g_pendingRatio = s.cacheRatio;
        g_cacheNow = cache;
    } else if (s.cacheRatio > 0) {
        bdd_setcacheratio(s.cacheRatio);
    }
    bdd_setmaxincrease(s.maxIncrease);
    g_minFree = s.minFreeNodes;
    g_growTo = s.growTo;
    if (s.maxNodes > 0 && g_growTo > s.maxNodes) g_growTo = s.maxNodes;
    bdd_setminfreenodes(g_growTo > nodes ? 99 : s.minFreeNodes);
    if (s.maxNodes > 0) {
        long cap = s.maxNodes < bdd_getallocnum() ? bdd_getallocnum() : s.maxNodes;
        bdd_setmaxnodenum(static_cast<int>(cap));
    }
    bdd_setvarnum(numVars < 2 ? 2 : numVars);
    g_lastFree = bdd_getallocnum();
    bdd_autoreorder(BDD_REORDER_NONE);
    g_start = Clock::now();
    g_share = s.reorderShare;
    g_free = s.reorderFreeSeconds;
    g_verbose = s.reorderVerbose;
    g_method = s.reorderMethod;
    g_wallCap = s.wallClockCap;
    bdd_reorder_hook(onReorder);
}

extern "C" void bdd_checkreorder(void);  // exported by libbdd, not declared in bdd.h

void bddEnablePairReordering(int numPairs, long firstLive) {
    // Last pair first: BuDDy keeps the blocks in a sorted list and walks it from the head on
    // each insertion, so ascending insertions cost pairs^2 (100,000 inputs: minutes), while
    // each descending one goes in at the head.
    for (int k = numPairs - 1; k >= 0; --k) bdd_intaddvarblock(2 * k, 2 * k + 1, BDD_REORDER_FIXED);
    g_blocks = numPairs > 0 ? numPairs : 1;
    if (firstLive > 0) {
        // BuDDy's own first threshold is the initial table size; one reordering of the
        // (still empty) BDDs resets it to twice the live nodes, so that our threshold
        // decides alone (a big table then keeps its warm caches).
        bdd_reorder_hook(nullptr);
        bdd_autoreorder(BDD_REORDER_SIFT);
        bdd_checkreorder();
        bdd_autoreorder(BDD_REORDER_NONE);
        bdd_reorder_hook(onReorder);
        g_next = firstLive;
    }
    g_reorder = true;
    g_armed = false;
    bddSafePoint();
}

long bddAllocatedNodes() { return bdd_getallocnum(); }
