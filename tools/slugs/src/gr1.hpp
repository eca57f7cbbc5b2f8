// The GR(1) core: builds the game's BDDs from a parsed Spec and computes the winning region
//   W = nu Z. AND_j mu Y. OR_i nu X. cox((G_j & Z') | Y' | (!A_i & X'))
//   cox(T) = forall x'. (rho_e -> exists y'. rho_s & T)
// with upstream slugs' semantics (environment moves first, Mealy system, a deadlocked
// environment loses), and the realizability check under both initial-state semantics.
//
// Implementation levers (each switchable, see GR1Options):
//  * relational products bdd_appex / bdd_appall instead of separate and/exists/forall;
//  * optional (--frontier): exists y' distributes over the disjunction in cox, so
//    exists y'.rho_s&(G_j&Z') is computed once per goal and exists y'.rho_s&Y' from the frontier
//    of Y (measured slower on basicEvasion than one relational product per cox, so off);
//  * conjunctively partitioned rho_e and rho_s (partition.hpp): the TRANS lines kept as
//    clusters, the x' and y' bits quantified early;
//  * Gauss-Seidel update of Z after each goal (Z := Z & Y_j), still the same greatest fixpoint;
//  * fixpoint recycling: the nu X iterations of a Z round start from the previous round's X;
//  * for a goal G_j = true (safety games), mu Y stops after one iteration once Y_1 <= Z;
//  * verdict-only stop: every Z iterate contains W and the realizability condition is
//    monotone in W, so once the initial condition fails on the current Z the verdict is
//    "unrealizable"; the default when no output needs W (--verdictOnly), and the older
//    --earlyTermination, which then hands on the last Z as an over-approximation of W.
#pragma once
#include "bddwrap.hpp"
#include "parser.hpp"
#include "partition.hpp"

#include <vector>

struct GR1Options {
    bool recycling = true;
    bool frontier = false;       // distribute exists y' over the cox disjunction (slower on basicEvasion)
    bool partitioned = true;     // conjunctively partitioned rho_e and rho_s
    long clusterNodes = 2000;    // partition cluster budget (BDD nodes)
    // ENV_TRANS budget where some primed input bit occurs in at least 8 of its lines and half
    // of them (0: clusterNodes there too).
    long sharedClusterNodes = 20000;
    bool earlyTermination = false;  // stop once the verdict is unrealizable; W over-approximated
    bool verdictOnly = false;       // the same stop, where no output needs W (counts unknown)
    bool gaussSeidel = true;
    bool robotics = false;       // --sysInitRoboticsSemantics
};

// Strategy layers of one goal at the final Z = W: Y[k] is the k-th iterate of mu Y
// (Y[0] = false) and X[k][i] the nu X fixpoint that produced Y[k+1] for assumption i.
struct GoalLayers {
    std::vector<BF> Y;
    std::vector<std::vector<BF>> X;
};

struct GR1Stats {
    int zRounds = 0, yIterations = 0, xIterations = 0, yShortcuts = 0;
    bool stoppedEarly = false;
    bool verdictStop = false;  // stopped by the verdict-only rule (W was not needed)
    double sysSeconds = 0, envSeconds = 0;  // time in exists y' and in forall x'
    int reclusters = 0;                     // relations re-clustered after a reordering
};

class GR1Game {
public:
    GR1Game(const Spec &spec, const GR1Options &opt);

    const Spec &spec;
    const VarManager &vm;
    GR1Options opt;
    BF initEnv, initSys;
    // rho_e and rho_s as single BDDs (strategies, counter-strategies); built on first use
    // when the relations are partitioned, so that the fixpoint never needs them.
    const BF &transEnv() const;
    const BF &transSys() const;
    PartitionedRelation envRel, sysRel;  // when opt.partitioned
    std::vector<BF> envLive, sysLive;  // assumptions A_i, guarantees G_j (never empty)
    GR1Stats stats;

    // exists y'. rho_s & T
    BF existsSysMove(const BF &T) const;
    // forall x'. rho_e -> E
    BF forallEnvMove(const BF &E) const;
    // The dual moves (counter-strategies): exists x'. rho_e & T and forall y'. (rho_s -> T).
    BF existsEnvMove(const BF &T) const;
    BF forallSysMove(const BF &T) const;
    BF cox(const BF &T) const {
        bddSafePoint();
        return forallEnvMove(existsSysMove(T));
    }

    BF winningRegion();
    bool realizable(const BF &W) const;
    // Recompute the layers of goal j relative to a fixed Z (normally W).
    GoalLayers goalLayers(int j, const BF &Z) const;

    // Progress lines on stderr (--progress): one per Z round.
    bool progress = false;

private:
    mutable BF transEnv_, transSys_;
    int clusteredAt_ = 0;  // reorderings before the clusters were (re)formed
    mutable bool haveEnv_ = false, haveSys_ = false;
    std::vector<BF> conjuncts(Section s) const;
    std::vector<int> lines(Section s) const;
    // mu Y for goal j at Z; if `layers` is non-null, records them.
    BF goalFixpoint(int j, const BF &Z, std::vector<std::vector<BF>> *recycle,
                    GoalLayers *layers) const;
    mutable GR1Stats *statsPtr_;
};
