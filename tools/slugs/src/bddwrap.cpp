#include "bddwrap.hpp"

#include "limits.hpp"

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

static void onGc(int pre, bddGbcStat *st) {
    if (pre) return;
    checkMemoryLimit();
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
    if (cache < 1024) cache = 1024;
    bdd_init(nodes, cache);
    bdd_error_hook(onBddError);
    bdd_gbc_hook(onGc);
    bdd_resize_hook(nullptr);
    bdd_reorder_verbose(0);
    if (s.cacheRatio > 0) bdd_setcacheratio(s.cacheRatio);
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
    bdd_autoreorder(BDD_REORDER_NONE);
}

void bddEnablePairReordering(int numPairs) {
    for (int k = 0; k < numPairs; ++k) bdd_intaddvarblock(2 * k, 2 * k + 1, BDD_REORDER_FIXED);
    bdd_autoreorder(BDD_REORDER_SIFT);
}

long bddAllocatedNodes() { return bdd_getallocnum(); }
