// Thin RAII layer over the BuDDy C API.  Everything else in the solver talks to BDDs only
// through `BF` (a reference-counted BDD handle) and the helpers declared here, so the BDD
// library can be swapped without touching the parser or the GR(1) core.
#pragma once
#include <bdd.h>
// bdd.h switches to BuDDy's own C++ class when compiled as C++; this layer uses the C API
// on raw node numbers instead, so undo its redirecting macros.
#undef bddtrue
#undef bddfalse
#undef bdd_init
#undef bdd_ithvar
#undef bdd_nithvar
#undef bdd_makeset
#undef bdd_ibuildcube
#undef bdd_anodecount
constexpr BDD bddfalse = 0;  // BuDDy's terminal nodes
constexpr BDD bddtrue = 1;

#include <string>
#include <vector>

class BF {
    BDD r_;

public:
    BF() : r_(bddfalse) {}
    explicit BF(BDD r) : r_(r) { bdd_addref(r_); }
    BF(const BF &o) : r_(o.r_) { bdd_addref(r_); }
    BF(BF &&o) noexcept : r_(o.r_) { o.r_ = bddfalse; }
    ~BF() { bdd_delref(r_); }
    BF &operator=(const BF &o) {
        if (r_ != o.r_) {
            bdd_delref(r_);
            r_ = o.r_;
            bdd_addref(r_);
        }
        return *this;
    }
    BF &operator=(BF &&o) noexcept {
        if (this != &o) {
            bdd_delref(r_);
            r_ = o.r_;
            o.r_ = bddfalse;
        }
        return *this;
    }
    BDD raw() const { return r_; }

    static BF t() { return BF(bddtrue); }
    static BF f() { return BF(bddfalse); }
    static BF var(int i) { return BF(bdd_ithvar(i)); }

    bool isTrue() const { return r_ == bddtrue; }
    bool isFalse() const { return r_ == bddfalse; }
    bool operator==(const BF &o) const { return r_ == o.r_; }
    bool operator!=(const BF &o) const { return r_ != o.r_; }

    BF operator!() const { return BF(bdd_not(r_)); }
    BF operator&(const BF &o) const { return BF(bdd_and(r_, o.r_)); }
    BF operator|(const BF &o) const { return BF(bdd_or(r_, o.r_)); }
    BF operator^(const BF &o) const { return BF(bdd_xor(r_, o.r_)); }
    BF &operator&=(const BF &o) { return *this = *this & o; }
    BF &operator|=(const BF &o) { return *this = *this | o; }
    BF implies(const BF &o) const { return BF(bdd_imp(r_, o.r_)); }

    // Quantification; `cube` is a conjunction of positive variables.
    BF exists(const BF &cube) const { return BF(bdd_exist(r_, cube.r_)); }
    BF forall(const BF &cube) const { return BF(bdd_forall(r_, cube.r_)); }
    // Relational products: exists cube. (this & o), forall cube. (this -> o).
    BF andExists(const BF &o, const BF &cube) const {
        return BF(bdd_appex(r_, o.r_, bddop_and, cube.r_));
    }
    BF impliesForall(const BF &o, const BF &cube) const {
        return BF(bdd_appall(r_, o.r_, bddop_imp, cube.r_));
    }
    BF replace(bddPair *p) const { return BF(bdd_replace(r_, p)); }
    BF restrict(const BF &cube) const { return BF(bdd_restrict(r_, cube.r_)); }
    BF satOneSet(const BF &vars, bool positive) const {
        return BF(bdd_satoneset(r_, vars.r_, positive ? bddtrue : bddfalse));
    }

    double satCount(const BF &vars) const { return bdd_satcountset(r_, vars.r_); }
    int nodeCount() const { return bdd_nodecount(r_); }
    int topVar() const { return bdd_var(r_); }
    BF low() const { return BF(bdd_low(r_)); }
    BF high() const { return BF(bdd_high(r_)); }
};

// Conjunction of positive literals of the given BDD variable indices.
BF makeCube(const std::vector<int> &vars);

struct BddSettings {
    int initialNodes = 2 << 20;
    int cacheRatio = 4;       // nodes per cache entry (bdd_setcacheratio)
    int cacheMin = 0;         // operator-cache entries at least (fixed until the table outgrows it)
    int maxIncrease = 1 << 22;
    int minFreeNodes = 20;     // percent free after a GC below which the table grows
    // Eager growth: until the table holds this many nodes, every garbage collection grows it
    // (BuDDy clears its operator caches at each GC, so fewer GCs keep the caches warm).
    long growTo = 8L << 20;
    long maxNodes = 0;         // 0: unlimited
    // Dynamic reordering (sifting with each v/v' pair kept together as one block).
    bool reorder = true;
    int reorderFirst = 1 << 14;  // live nodes at the first reordering (initial table size)
    double reorderShare = 0.5;   // reordering may take at most this share of the run time...
    double reorderFreeSeconds = 1.0;  // ...once it has used this many seconds
    bool reorderVerbose = false;
    bool wallClockCap = false;   // the time cap on wall seconds (default: counted in work)
    int reorderMethod = BDD_REORDER_SIFT;
};

struct ReorderStats {
    int count = 0;
    double seconds = 0;
    bool capped = false;   // the time cap switched reordering off at some point
};

// Initialise BuDDy with `numVars` variables; installs quiet handlers.
void bddStart(int numVars, const BddSettings &s);
// Keep variables 2k and 2k+1 adjacent under reordering; arm automatic sifting.
// firstLive > 0: the first reordering waits for that many live nodes, whatever the table size.
void bddEnablePairReordering(int numPairs, long firstLive = 0);
// Called between BDD operations (no raw node numbers held): re-arms automatic reordering
// once the time spent reordering is again below the cap.
void bddSafePoint();
const ReorderStats &bddReorderStats();
struct GcStats {
    int count = 0;       // garbage collections (each clears BuDDy's operator caches)
    double seconds = 0;  // CPU seconds spent in them
};
const GcStats &bddGcStats();
// Nodes currently allocated in the node table (for the JSON summary).
long bddAllocatedNodes();
