#include "gr1.hpp"

#include <chrono>
#include <cstdio>

namespace {
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }
}  // namespace

GR1Game::GR1Game(const Spec &s, const GR1Options &o) : spec(s), vm(s.vars), opt(o), statsPtr_(&stats) {
    initEnv = spec.conjunction(S_ENV_INIT);
    initSys = spec.conjunction(S_SYS_INIT);
    if (opt.partitioned) {
        // Operands: E = exists y'. rho_s & T depends on everything but y'; T on the primed
        // variables (Z', Y', X' and mostly primed goals).
        std::vector<int> notY = vm.unprimedVars(), primed = vm.inputVars(true);
        notY.insert(notY.end(), primed.begin(), primed.end());
        std::vector<int> ys = vm.outputVars(true);
        primed.insert(primed.end(), ys.begin(), ys.end());
        envRel = PartitionedRelation(conjuncts(S_ENV_TRANS), vm.inputVars(true), notY, opt.clusterNodes,
                                     lines(S_ENV_TRANS), opt.sharedClusterNodes);
        sysRel = PartitionedRelation(conjuncts(S_SYS_TRANS), ys, primed, opt.clusterNodes, lines(S_SYS_TRANS));
        clusteredAt_ = bddReorderStats().count;
    } else {
        transEnv_ = spec.conjunction(S_ENV_TRANS);
        transSys_ = spec.conjunction(S_SYS_TRANS);
        haveEnv_ = haveSys_ = true;
    }
    for (const auto &f : spec.formulas[S_ENV_LIVENESS]) envLive.push_back(spec.build(f));
    for (const auto &f : spec.formulas[S_SYS_LIVENESS]) sysLive.push_back(spec.build(f));
    if (envLive.empty()) envLive.push_back(BF::t());
    if (sysLive.empty()) sysLive.push_back(BF::t());
}

std::vector<int> GR1Game::lines(Section s) const {
    std::vector<int> r;
    for (const auto &f : spec.formulas[s]) r.push_back(f.line);
    return r;
}

std::vector<BF> GR1Game::conjuncts(Section s) const {
    std::vector<BF> r;
    for (const auto &f : spec.formulas[s]) {
        bddSafePoint();
        r.push_back(spec.build(f));
    }
    return r;
}

const BF &GR1Game::transEnv() const {
    if (!haveEnv_) {
        transEnv_ = envRel.conjunction();
        haveEnv_ = true;
    }
    return transEnv_;
}

const BF &GR1Game::transSys() const {
    if (!haveSys_) {
        transSys_ = sysRel.conjunction();
        haveSys_ = true;
    }
    return transSys_;
}

BF GR1Game::existsSysMove(const BF &T) const {
    auto t0 = Clock::now();
    BF r = opt.partitioned ? sysRel.andExists(T) : transSys_.andExists(T, vm.cubePrimedOutputs);
    statsPtr_->sysSeconds += since(t0);
    return r;
}

BF GR1Game::forallEnvMove(const BF &E) const {
    auto t0 = Clock::now();
    BF r = opt.partitioned ? envRel.impliesForall(E) : transEnv_.impliesForall(E, vm.cubePrimedInputs);
    statsPtr_->envSeconds += since(t0);
    return r;
}

BF GR1Game::existsEnvMove(const BF &T) const {
    return opt.partitioned ? envRel.andExists(T) : transEnv_.andExists(T, vm.cubePrimedInputs);
}

BF GR1Game::forallSysMove(const BF &T) const {
    return opt.partitioned ? sysRel.impliesForall(T) : transSys_.impliesForall(T, vm.cubePrimedOutputs);
}

BF GR1Game::goalFixpoint(int j, const BF &Z, std::vector<std::vector<BF>> *recycle,
                         GoalLayers *layers) const {
    BF ZG = sysLive[j] & vm.prime(Z);                          // G_j & Z'
    BF PZ = opt.frontier ? existsSysMove(ZG) : BF();           // exists y'. rho_s & G_j & Z'
    BF Y = BF::f(), PY = BF::f();                              // PY = exists y'. rho_s & Y'
    if (layers) layers->Y.push_back(Y);
    for (size_t k = 0;; ++k) {
        ++statsPtr_->yIterations;
        // Frontier mode: E_base = exists y'. rho_s & (G_j&Z' | Y'), kept incrementally.
        // Plain mode: the target T_base = G_j&Z' | Y' (primed variables only).
        BF base = opt.frontier ? (PZ | PY) : (ZG | vm.prime(Y));
        BF Ynew = Y;
        std::vector<BF> xs;
        for (size_t i = 0; i < envLive.size(); ++i) {
            BF notA = !envLive[i];
            BF X;
            if (notA.isFalse()) {
                ++statsPtr_->xIterations;
                X = opt.frontier ? forallEnvMove(base) : cox(base);
            } else {
                X = BF::t();
                if (recycle && k < recycle->size() && i < (*recycle)[k].size()) X = (*recycle)[k][i];
                for (;;) {
                    ++statsPtr_->xIterations;
                    BF Xn = opt.frontier ? forallEnvMove(base | existsSysMove(notA & vm.prime(X)))
                                         : cox(base | (notA & vm.prime(X)));
                    if (Xn == X) break;
                    X = Xn;
                }
            }
            xs.push_back(X);
            Ynew |= X;
        }
        if (recycle) {
            if (recycle->size() <= k) recycle->resize(k + 1);
            (*recycle)[k] = xs;
        }
        if (Ynew == Y) break;
        if (layers) {
            layers->X.push_back(xs);
            layers->Y.push_back(Ynew);
        }
        if (opt.frontier) PY |= existsSysMove(vm.prime(Ynew & !Y));
        Y = Ynew;
        // With G_j = true the target is Z' | Y'; once Y <= Z it equals the previous target Z',
        // so the next iterate would repeat this one: skip the confirming iteration (halves the
        // work of safety games).
        if (k == 0 && sysLive[j].isTrue() && (Y & !Z).isFalse()) {
            ++statsPtr_->yShortcuts;
            break;
        }
    }
    return Y;
}

BF GR1Game::winningRegion() {
    auto t0 = Clock::now();
    BF Z = BF::t();
    std::vector<std::vector<std::vector<BF>>> recycle(sysLive.size());
    for (;;) {
        ++stats.zRounds;
        if (opt.partitioned && bddReorderStats().count != clusteredAt_) {
            // Sifting shrinks the clusters (they were formed in the declaration order):
            // neighbours that now fit the budget together become one.
            clusteredAt_ = bddReorderStats().count;
            if (envRel.recluster()) ++stats.reclusters;
            if (sysRel.recluster()) ++stats.reclusters;
        }
        BF Zold = Z;
        BF Zjac = BF::t();
        for (size_t j = 0; j < sysLive.size(); ++j) {
            BF Yj = goalFixpoint(static_cast<int>(j), Z, opt.recycling ? &recycle[j] : nullptr, nullptr);
            if (opt.gaussSeidel) Z &= Yj;
            else Zjac &= Yj;
        }
        if (!opt.gaussSeidel) Z = Z & Zjac;
        if (progress) {
            std::fprintf(stderr, "progress: fixpoint round %d: Z has %d nodes; %d Y, %d X iterations so far; %.1f s\n",
                         stats.zRounds, Z.nodeCount(), stats.yIterations, stats.xIterations, since(t0));
            std::fflush(stderr);
        }
        if ((opt.earlyTermination || opt.verdictOnly) && Z != Zold && !realizable(Z)) {
            // W <= Z and realizability is monotone in W: unrealizable, whatever rounds remain.
            stats.stoppedEarly = true;
            stats.verdictStop = opt.verdictOnly;
            if (progress) {
                std::fprintf(stderr, "progress: the initial condition fails on Z (a superset of W) after round %d: "
                             "unrealizable; the fixpoint stops here (%s)\n", stats.zRounds,
                             opt.verdictOnly ? "W not computed" : "W over-approximated");
                std::fflush(stderr);
            }
            return Z;
        }
        if (Z == Zold) return Z;
    }
}

bool GR1Game::realizable(const BF &W) const {
    if (opt.robotics) return (initEnv & initSys).implies(W).isTrue();
    BF e = initSys.andExists(W, vm.cubeOutputs);
    return initEnv.impliesForall(e, vm.cubeInputs).isTrue();
}

GoalLayers GR1Game::goalLayers(int j, const BF &Z) const {
    GoalLayers l;
    goalFixpoint(j, Z, nullptr, &l);
    return l;
}
