// Enumerating the satisfying assignments of a BDD over a list of BuDDy variables.
#pragma once
#include "bddwrap.hpp"

#include <functional>
#include <vector>

// Calls `f` with every full assignment to `vars` (in the given order) satisfying `b`,
// whose support must lie within `vars`.
inline void forEachAssignment(const BF &b, const std::vector<int> &vars,
                              const std::function<void(const std::vector<bool> &)> &f) {
    std::vector<bool> val(vars.size());
    std::function<void(const BF &, size_t)> rec = [&](const BF &n, size_t k) {
        if (n.isFalse()) return;
        if (k == vars.size()) {
            f(val);
            return;
        }
        BF v = BF::var(vars[k]);
        val[k] = false;
        rec(n.restrict(!v), k + 1);
        val[k] = true;
        rec(n.restrict(v), k + 1);
    };
    rec(b, 0);
}

// One satisfying assignment to `vars`, preferring false.
inline std::vector<bool> firstAssignment(const BF &b, const std::vector<int> &vars) {
    std::vector<bool> val(vars.size(), false);
    BF n = b;
    for (size_t k = 0; k < vars.size(); ++k) {
        BF v = BF::var(vars[k]);
        BF lo = n.restrict(!v);
        if (!lo.isFalse()) {
            n = lo;
        } else {
            val[k] = true;
            n = n.restrict(v);
        }
    }
    return val;
}
