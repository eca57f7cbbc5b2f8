// --explicitStrategy [--jsonOutput]: the strategy as an explicit Mealy machine in upstream's
// text (or JSON) layout.  A state is a position (all unprimed variables) with the goal the
// system is pursuing ("rank").  Initial states: ENV_INIT & SYS_INIT & W.  From every state,
// one successor per input allowed by ENV_TRANS: the system's answer chosen from the goal
// moves first, else from the progress moves (strategy.hpp).
#include "explicit_enum.hpp"
#include "strategy.hpp"

#include <deque>
#include <map>
#include <stdexcept>

void writeExplicitStrategy(const Run &run, std::FILE *out) {
    const VarManager &vm = run.spec.vars;
    const GR1Game &g = run.game;
    StrategyRelations s = buildStrategy(run);
    long limit = run.opt.explicitStateLimit;

    std::map<std::pair<std::vector<bool>, int>, long> ids;
    std::vector<std::pair<std::vector<bool>, int>> states;
    std::deque<long> todo;
    auto stateId = [&](const std::vector<bool> &p, int j) {
        auto key = std::make_pair(p, j);
        auto it = ids.find(key);
        if (it != ids.end()) return it->second;
        if (static_cast<long>(states.size()) >= limit)
            throw std::runtime_error("Error: explicit strategy exceeds " + std::to_string(limit) +
                                     " states (raise --explicitStateLimit).");
        long id = static_cast<long>(states.size());
        ids[key] = id;
        states.push_back(key);
        todo.push_back(id);
        return id;
    };
    std::vector<int> unprimed = vm.unprimedVars();
    forEachAssignment(g.initEnv & g.initSys & run.W, unprimed, [&](const std::vector<bool> &p) {
        stateId(p, 0);
    });
    std::vector<std::vector<long>> succ;
    std::vector<int> inVarsP = vm.inputVars(true), outVarsP = vm.outputVars(true);
    while (!todo.empty()) {
        long id = todo.front();
        todo.pop_front();
        std::vector<bool> p = states[id].first;
        int j = states[id].second;
        BF pc = positionCube(vm, p, false);
        BF env = (g.transEnv() & pc).exists(vm.cubeUnprimed);
        std::vector<long> next;
        forEachAssignment(env, inVarsP, [&](const std::vector<bool> &x) {
            BF m = BF::t();
            for (size_t k = 0; k < inVarsP.size(); ++k) m &= x[k] ? BF::var(inVarsP[k]) : !BF::var(inVarsP[k]);
            BF here = pc & m;
            int nj = (j + 1) % s.goals;
            BF ys = (s.goal[j] & here).exists(vm.cubeUnprimed & vm.cubePrimedInputs);
            if (ys.isFalse()) {
                nj = j;
                ys = (s.rest[j] & here).exists(vm.cubeUnprimed & vm.cubePrimedInputs);
            }
            if (ys.isFalse()) return;  // cannot happen for positions of the strategy
            std::vector<bool> y = firstAssignment(ys, outVarsP);
            std::vector<bool> q(vm.numPairs());
            size_t xi = 0, yi = 0;
            for (int d = 0; d < vm.numPairs(); ++d) q[d] = vm.decls[d].input ? x[xi++] : y[yi++];
            next.push_back(stateId(q, nj));
        });
        if (static_cast<long>(succ.size()) <= id) succ.resize(id + 1);
        succ[id] = next;
    }
    succ.resize(states.size());

    if (run.opt.jsonOutput) {
        std::fprintf(out, "{\"version\": 0,\n \"slugs\": \"native-buddy\",\n \"variables\": [");
        for (int d = 0; d < vm.numPairs(); ++d) std::fprintf(out, "%s\"%s\"", d ? ", " : "", vm.decls[d].name.c_str());
        std::fprintf(out, "],\n \"nodes\": {\n");
        for (size_t i = 0; i < states.size(); ++i) {
            std::fprintf(out, "\"%zu\": {\"rank\": %d, \"state\": [", i, states[i].second);
            for (int d = 0; d < vm.numPairs(); ++d) std::fprintf(out, "%s%d", d ? ", " : "", states[i].first[d] ? 1 : 0);
            std::fprintf(out, "],\n    \"trans\": [");
            for (size_t k = 0; k < succ[i].size(); ++k) std::fprintf(out, "%s%ld", k ? ", " : "", succ[i][k]);
            std::fprintf(out, "]}%s\n", i + 1 < states.size() ? "," : "");
        }
        std::fprintf(out, "}}\n");
    } else {
        for (size_t i = 0; i < states.size(); ++i) {
            std::fprintf(out, "State %zu with rank %d -> <", i, states[i].second);
            for (int d = 0; d < vm.numPairs(); ++d)
                std::fprintf(out, "%s%s:%d", d ? ", " : "", vm.decls[d].name.c_str(), states[i].first[d] ? 1 : 0);
            std::fprintf(out, ">\n\tWith successors : ");
            for (size_t k = 0; k < succ[i].size(); ++k) std::fprintf(out, "%s%ld", k ? ", " : "", succ[i][k]);
            std::fprintf(out, "\n\n");
        }
    }
}
