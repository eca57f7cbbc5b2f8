#include "strategy.hpp"

int goalBits(int goals) {
    int b = 1;
    while ((1 << b) < goals) ++b;
    return b;
}

int goalBitVar(const VarManager &vm, int b) { return 2 * vm.numPairs() + b; }

int stratTypeVar(const VarManager &vm, int goals) { return 2 * vm.numPairs() + goalBits(goals); }

BF positionCube(const VarManager &vm, const std::vector<bool> &values, bool primed) {
    BF c = BF::t();
    for (int d = vm.numPairs() - 1; d >= 0; --d) {
        BF v = BF::var(primed ? VarManager::primedVar(d) : VarManager::unprimedVar(d));
        c &= values[d] ? v : !v;
    }
    return c;
}

StrategyRelations buildStrategy(const Run &run) {
    const GR1Game &g = run.game;
    const VarManager &vm = run.spec.vars;
    StrategyRelations s;
    s.goals = static_cast<int>(g.sysLive.size());
    BF Wp = vm.prime(run.W);
    for (int j = 0; j < s.goals; ++j) {
        GoalLayers L = g.goalLayers(j, run.W);
        BF goal = g.transSys() & g.sysLive[j] & Wp;
        BF covered = goal.exists(vm.cubePrimedOutputs);
        BF rest = BF::f();
        for (size_t k = 0; k < L.X.size(); ++k) {
            BF Yprev = vm.prime(L.Y[k]);
            for (size_t i = 0; i < L.X[k].size(); ++i) {
                BF target = Yprev | ((!g.envLive[i]) & vm.prime(L.X[k][i]));
                BF cand = g.transSys() & target & !covered;
                rest |= cand;
                covered |= cand.exists(vm.cubePrimedOutputs);
            }
        }
        s.goal.push_back(goal);
        s.rest.push_back(rest);
    }
    return s;
}
