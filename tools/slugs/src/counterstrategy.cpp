// --counterStrategy: when unrealizable, an explicit environment counter-play from the
// initial positions the system cannot win.  Computed from the dual fixpoint
//   !W = mu Z. OR_j nu Y. AND_i mu X. cex((!G_j | Z') & Y' & (A_i | X'))
//   cex(T) = exists x'. rho_e & forall y'. (rho_s -> T)
// A state is (position, blocked goal j, next assumption i); its "rank" (r, j, i) shows the
// layer r of Z.  The environment's input keeps the play in Y_{r,j}, reaches goal j only by
// dropping to a lower layer, and moves towards an A_i transition (then i advances).
// Successors: every output the system may answer (none when the system is stuck).
#include "explicit_enum.hpp"
#include "strategy.hpp"

#include <deque>
#include <map>
#include <stdexcept>
#include <tuple>

namespace {

struct Layer {  // one (r, j): Y and per assumption i the mu X layers
    BF Y;
    std::vector<std::vector<BF>> X;
};

}  // namespace

void writeCounterStrategy(const Run &run, std::FILE *out) {
    const VarManager &vm = run.spec.vars;
    const GR1Game &g = run.game;
    auto cex = [&](const BF &T) {
        return g.existsEnvMove(g.forallSysMove(T));
    };
    size_t nj = g.sysLive.size(), ni = g.envLive.size();
    std::vector<BF> Zc{BF::f()};            // Zc[r]: positions of rank < r
    std::vector<std::vector<Layer>> layers;  // layers[r][j]
    for (;;) {
        BF Zp = vm.prime(Zc.back());
        BF Znext = Zc.back();
        std::vector<Layer> lr(nj);
        for (size_t j = 0; j < nj; ++j) {
            BF Y = BF::t();
            BF goalPart = (!g.sysLive[j]) | Zp;
            for (;;) {
                BF Yp = vm.prime(Y);
                BF Ynew = BF::t();
                std::vector<std::vector<BF>> xs(ni);
                for (size_t i = 0; i < ni; ++i) {
                    BF X = BF::f();
                    xs[i].push_back(X);
                    for (;;) {
                        BF Xn = cex(goalPart & Yp & (g.envLive[i] | vm.prime(X)));
                        if (Xn == X) break;
                        X = Xn;
                        xs[i].push_back(X);
                    }
                    Ynew &= X;
                }
                if (Ynew == Y) {
                    lr[j] = {Y, xs};
                    break;
                }
                Y = Ynew;
            }
            Znext |= lr[j].Y;
        }
        if (Znext == Zc.back()) break;
        layers.push_back(lr);
        Zc.push_back(Znext);
    }
    if (Zc.back() != !run.W)
        std::fprintf(stderr, "Warning: counter-strategy region differs from the complement of W.\n");

    std::vector<int> unprimed = vm.unprimedVars();
    std::vector<int> inP = vm.inputVars(true), outP = vm.outputVars(true);
    auto rankOf = [&](const BF &pc) {
        for (size_t r = 1; r < Zc.size(); ++r)
            if (!(Zc[r] & pc).isFalse()) return static_cast<int>(r) - 1;
        return -1;
    };
    using Key = std::tuple<std::vector<bool>, int, int>;
    std::map<Key, long> ids;
    std::vector<Key> states;
    std::deque<long> todo;
    long limit = run.opt.explicitStateLimit;
    auto stateId = [&](const std::vector<bool> &p, int j, int i) {
        Key k{p, j, i};
        auto it = ids.find(k);
        if (it != ids.end()) return it->second;
        if (static_cast<long>(states.size()) >= limit)
            throw std::runtime_error("Error: counter-strategy exceeds " + std::to_string(limit) + " states.");
        long id = static_cast<long>(states.size());
        ids[k] = id;
        states.push_back(k);
        todo.push_back(id);
        return id;
    };
    auto chooseGoal = [&](const BF &pc, int r) {
        for (size_t j = 0; j < nj; ++j)
            if (!(layers[r][j].Y & pc).isFalse()) return static_cast<int>(j);
        return 0;
    };
    BF lose = !run.W;
    BF init = run.opt.robotics ? (g.initEnv & g.initSys & lose)
                               : (g.initEnv & g.initSys & g.initSys.impliesForall(lose, vm.cubeOutputs));
    forEachAssignment(init, unprimed, [&](const std::vector<bool> &p) {
        BF pc = positionCube(vm, p, false);
        int r = rankOf(pc);
        if (r >= 0) stateId(p, chooseGoal(pc, r), 0);
    });
    std::vector<std::vector<long>> succ;
    std::vector<int> rank(1, 0);
    while (!todo.empty()) {
        long id = todo.front();
        todo.pop_front();
        auto [p, j, i] = states[id];
        BF pc = positionCube(vm, p, false);
        int r = rankOf(pc);
        const Layer &L = layers[r][j];
        size_t l = 1;
        while (l < L.X[i].size() && (L.X[i][l] & pc).isFalse()) ++l;
        BF target = ((!g.sysLive[j]) | vm.prime(Zc[r])) & vm.prime(L.Y) &
                    (g.envLive[i] | vm.prime(L.X[i][l - 1]));
        BF good = (g.transEnv() & pc & g.transSys().impliesForall(target, vm.cubePrimedOutputs))
                      .exists(vm.cubeUnprimed);
        std::vector<long> next;
        if (!good.isFalse()) {
            std::vector<bool> x = firstAssignment(good, inP);
            BF m = BF::t();
            for (size_t k = 0; k < inP.size(); ++k) m &= x[k] ? BF::var(inP[k]) : !BF::var(inP[k]);
            BF ys = (g.transSys() & pc & m).exists(vm.cubeUnprimed & vm.cubePrimedInputs);
            forEachAssignment(ys, outP, [&](const std::vector<bool> &y) {
                std::vector<bool> q(vm.numPairs());
                size_t xi = 0, yi = 0;
                for (int d = 0; d < vm.numPairs(); ++d) q[d] = vm.decls[d].input ? x[xi++] : y[yi++];
                BF qc = positionCube(vm, q, false);
                BF edge = pc & vm.prime(qc);
                int ni2 = (g.envLive[i] & edge).isFalse() ? i : static_cast<int>((i + 1) % ni);
                int rq = rankOf(qc);
                int jq = j;
                if (rq != r) {
                    jq = chooseGoal(qc, rq);
                    ni2 = 0;
                }
                next.push_back(stateId(q, jq, ni2));
            });
        }
        if (static_cast<long>(succ.size()) <= id) succ.resize(id + 1);
        succ[id] = next;
    }
    succ.resize(states.size());
    for (size_t s = 0; s < states.size(); ++s) {
        auto [p, j, i] = states[s];
        int r = rankOf(positionCube(vm, p, false));
        std::fprintf(out, "State %zu with rank (%d,%d,%d) -> <", s, r, j, i);
        for (int d = 0; d < vm.numPairs(); ++d)
            std::fprintf(out, "%s%s:%d", d ? ", " : "", vm.decls[d].name.c_str(), p[d] ? 1 : 0);
        std::fprintf(out, ">\n\tWith successors : ");
        for (size_t k = 0; k < succ[s].size(); ++k) std::fprintf(out, "%s%ld", k ? ", " : "", succ[s][k]);
        std::fprintf(out, "\n\n");
    }
}
