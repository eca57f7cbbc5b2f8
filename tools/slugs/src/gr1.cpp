#include "gr1.hpp"

#include <cstdlib>
#include <set>

GR1Game::GR1Game(const Spec &s, const GR1Options &o) : spec(s), vm(s.vars), opt(o), statsPtr_(&stats) {
    initEnv = spec.conjunction(S_ENV_INIT);
    initSys = spec.conjunction(S_SYS_INIT);
    transEnv = spec.conjunction(S_ENV_TRANS);
    if (opt.partitioned) buildPartition();
    transSys = spec.conjunction(S_SYS_TRANS);
    for (const auto &f : spec.formulas[S_ENV_LIVENESS]) envLive.push_back(spec.build(f));
    for (const auto &f : spec.formulas[S_SYS_LIVENESS]) sysLive.push_back(spec.build(f));
    if (envLive.empty()) envLive.push_back(BF::t());
    if (sysLive.empty()) sysLive.push_back(BF::t());
}

void GR1Game::buildPartition() {
    // Cluster the SYS_TRANS conjuncts (file order) until a cluster exceeds clusterNodes.
    std::vector<BF> clusters;
    BF cur = BF::t();
    for (const auto &f : spec.formulas[S_SYS_TRANS]) {
        BF g = spec.build(f);
        BF m = cur & g;
        if (!cur.isTrue() && m.nodeCount() > opt.clusterNodes) {
            clusters.push_back(cur);
            cur = g;
        } else {
            cur = m;
        }
    }
    clusters.push_back(cur);
    // Early quantification: clusters are applied in order, and each y' bit is quantified
    // right after the last cluster that mentions it (bits in no cluster: before the first).
    std::vector<int> ys = vm.outputVars(true);
    std::vector<int> last(ys.size(), -1);
    for (size_t c = 0; c < clusters.size(); ++c) {
        BF sup(bdd_support(clusters[c].raw()));
        int *vars = nullptr;
        int n = 0;
        bdd_scanset(sup.raw(), &vars, &n);
        std::set<int> s(vars, vars + n);
        free(vars);
        for (size_t k = 0; k < ys.size(); ++k)
            if (s.count(ys[k])) last[k] = static_cast<int>(c);
    }
    parts_.clear();
    std::vector<int> none;
    for (size_t k = 0; k < ys.size(); ++k)
        if (last[k] < 0) none.push_back(ys[k]);
    quantifyFirst_ = makeCube(none);
    for (size_t c = 0; c < clusters.size(); ++c) {
        std::vector<int> q;
        for (size_t k = 0; k < ys.size(); ++k)
            if (last[k] == static_cast<int>(c)) q.push_back(ys[k]);
        parts_.push_back({clusters[c], makeCube(q)});
    }
}

BF GR1Game::existsSysMove(const BF &T) const {
    if (!opt.partitioned) return transSys.andExists(T, vm.cubePrimedOutputs);
    BF acc = quantifyFirst_.isTrue() ? T : T.exists(quantifyFirst_);
    for (const auto &p : parts_) acc = p.rel.andExists(acc, p.quantifyAfter);
    return acc;
}

BF GR1Game::forallEnvMove(const BF &E) const { return transEnv.impliesForall(E, vm.cubePrimedInputs); }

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
    BF Z = BF::t();
    std::vector<std::vector<std::vector<BF>>> recycle(sysLive.size());
    for (;;) {
        ++stats.zRounds;
        BF Zold = Z;
        BF Zjac = BF::t();
        for (size_t j = 0; j < sysLive.size(); ++j) {
            BF Yj = goalFixpoint(static_cast<int>(j), Z, opt.recycling ? &recycle[j] : nullptr, nullptr);
            if (opt.gaussSeidel) Z &= Yj;
            else Zjac &= Yj;
        }
        if (!opt.gaussSeidel) Z = Z & Zjac;
        if (opt.earlyTermination && !realizable(Z)) {
            stats.stoppedEarly = true;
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
