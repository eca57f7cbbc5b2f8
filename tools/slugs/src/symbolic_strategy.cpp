// --symbolicStrategy FILE: the strategy as one BDD in DDDMP text (upstream's layout):
// variables in creation order (each v, then v'), then the goal-counter bits _jx_b0...
// and strat_type; `# Num goals: n` and one `#<TAB>i: name` comment line per variable first.
// S(v, v', jx, strat_type) holds iff, while pursuing goal jx, the system may answer the
// position v and input x' with outputs y'; strat_type = 1 marks moves that reach the goal
// (the counter then moves to jx+1 mod n), strat_type = 0 the moves that make progress.
#include "dddmp.hpp"
#include "strategy.hpp"

#include <stdexcept>

void writeSymbolicStrategy(const Run &run, const std::string &path) {
    const VarManager &vm = run.spec.vars;
    StrategyRelations s = buildStrategy(run);
    int nb = goalBits(s.goals);
    BF st = BF::var(stratTypeVar(vm, s.goals));
    BF S = BF::f();
    for (int j = 0; j < s.goals; ++j) {
        BF jx = BF::t();
        for (int b = nb - 1; b >= 0; --b) {
            BF v = BF::var(goalBitVar(vm, b));
            jx &= ((j >> b) & 1) ? v : !v;
        }
        S |= jx & ((st & s.goal[j]) | ((!st) & s.rest[j]));
    }
    DddmpVars dv;
    for (int v = 0; v < 2 * vm.numPairs(); ++v) {
        dv.names.push_back(vm.bddVarName(v));
        dv.bddVar.push_back(v);
    }
    for (int b = 0; b < nb; ++b) {
        dv.names.push_back("_jx_b" + std::to_string(b));
        dv.bddVar.push_back(goalBitVar(vm, b));
    }
    dv.names.push_back("strat_type");
    dv.bddVar.push_back(stratTypeVar(vm, s.goals));
    std::vector<std::string> comments{"# Num goals: " + std::to_string(s.goals)};
    for (size_t i = 0; i < dv.names.size(); ++i)
        comments.push_back("#\t" + std::to_string(i) + ": " + dv.names[i]);
    OutputFile out(path);
    if (!writeDddmp(out.get(), S, dv, false, comments))
        throw std::runtime_error("Error: could not write the symbolic strategy to '" + path + "'.");
    out.commit("the symbolic strategy");
}
