#include "partition.hpp"

#include <algorithm>
#include <cstdlib>
#include <unordered_map>
#include <unordered_set>

namespace {

constexpr size_t kSharedConjuncts = 8;  // a variable of Q in this many conjuncts (and half) is shared

std::vector<int> supportVars(const BF &f) {
    BF sup(bdd_support(f.raw()));
    int *vars = nullptr;
    int n = 0;
    bdd_scanset(sup.raw(), &vars, &n);
    std::vector<int> out(vars, vars + n);
    std::free(vars);
    return out;
}

// Conjuncts up to which the greedy schedule runs (it costs conjuncts^2 x support).
constexpr size_t kGreedyLimit = 4096;

// The greedy schedule: indices of `conjuncts` in application order.  `sup[i]` is the support
// of conjunct i, `isQ` marks the quantified variables, `present` the variables the operand
// (T or E) is assumed to depend on.
std::vector<size_t> schedule(const std::vector<std::vector<int>> &sup, const std::vector<bool> &isQ,
                             std::vector<bool> present) {
    size_t m = sup.size();
    auto q = [&](int v) { return v < static_cast<int>(isQ.size()) && isQ[v]; };
    std::unordered_map<int, int> left;  // Q variable -> remaining conjuncts using it
    for (const auto &s : sup)
        for (int v : s)
            if (q(v)) ++left[v];
    std::vector<bool> done(m, false);
    std::vector<size_t> order;
    for (size_t step = 0; step < m; ++step) {
        size_t best = m;
        int bestFreed = -1, bestNew = 0;
        for (size_t i = 0; i < m; ++i) {
            if (done[i]) continue;
            int freed = 0, fresh = 0;
            for (int v : sup[i]) {
                if (q(v) && left[v] == 1) ++freed;
                if (!q(v) && (v >= static_cast<int>(present.size()) || !present[v])) ++fresh;
            }
            if (freed > bestFreed || (freed == bestFreed && fresh < bestNew)) {
                best = i;
                bestFreed = freed;
                bestNew = fresh;
            }
        }
        done[best] = true;
        order.push_back(best);
        for (int v : sup[best]) {
            if (q(v)) --left[v];
            if (v >= static_cast<int>(present.size())) present.resize(v + 1, false);
            present[v] = true;
        }
    }
    return order;
}

}  // namespace

PartitionedRelation::PartitionedRelation(const std::vector<BF> &conjuncts,
                                         const std::vector<int> &quantified,
                                         const std::vector<int> &operand, long clusterNodes,
                                         const std::vector<int> &labels, long sharedNodes)
    : quantified_(quantified), budget_(clusterNodes), conjuncts_(static_cast<int>(conjuncts.size())) {
    std::vector<bool> isQ, present;
    for (int v : operand) {
        if (v >= static_cast<int>(present.size())) present.resize(v + 1, false);
        present[v] = true;
    }
    for (int v : quantified) {
        if (v >= static_cast<int>(isQ.size())) isQ.resize(v + 1, false);
        isQ[v] = true;
    }
    // Conjuncts that are TRUE, or the same BDD as an earlier one, change nothing: they are
    // left out before the schedule (200,000 trivial TRANS lines are one pass, not a greedy
    // schedule quadratic in the lines).
    std::vector<size_t> keep;
    {
        std::unordered_set<BDD> seen;
        for (size_t i = 0; i < conjuncts.size(); ++i)
            if (!conjuncts[i].isTrue() && seen.insert(conjuncts[i].raw()).second) keep.push_back(i);
    }
    std::vector<std::vector<int>> sup;
    for (size_t i : keep) sup.push_back(supportVars(conjuncts[i]));
    std::unordered_map<int, size_t> uses;  // variable of Q -> conjuncts mentioning it
    for (const auto &vs : sup)
        for (int v : vs)
            if (v < static_cast<int>(isQ.size()) && isQ[v]) ++uses[v];
    for (const auto &[v, n] : uses)
        if (n >= kSharedConjuncts && 2 * n >= conjuncts.size()) ++shared_;
    if (shared_ > 0 && sharedNodes > 0) budget_ = sharedNodes;
    std::vector<BF> parts;
    std::vector<std::vector<int>> partLabels;
    std::vector<size_t> order;
    if (keep.size() <= kGreedyLimit) {
        order = schedule(sup, isQ, present);
    } else {  // the greedy schedule is quadratic in the conjuncts: the file's order beyond this
        order.resize(keep.size());
        for (size_t j = 0; j < keep.size(); ++j) order[j] = j;
    }
    for (size_t j : order) {
        size_t i = keep[j];
        parts.push_back(conjuncts[i]);
        partLabels.push_back({i < labels.size() ? labels[i] : static_cast<int>(i)});
    }
    merge(parts, partLabels);
}

void PartitionedRelation::merge(const std::vector<BF> &parts, const std::vector<std::vector<int>> &partLabels) {
    // Clusters: consecutive parts within the node budget.  Conjoin only what fits: a part
    // already over the budget stays alone (its conjunction with the next one could be as
    // large as the product of both).
    std::vector<BF> clusters;
    labels_.clear();
    for (size_t i = 0; i < parts.size(); ++i) {
        bddSafePoint();
        const BF &g = parts[i];
        if (clusters.empty()) {
            clusters.push_back(g);
            labels_.push_back(partLabels[i]);
            continue;
        }
        BF &cur = clusters.back();
        bool fits = cur.nodeCount() <= budget_ && g.nodeCount() <= budget_;
        BF merged = fits ? (cur & g) : BF();
        if (fits && merged.nodeCount() <= budget_) {
            cur = merged;
            labels_.back().insert(labels_.back().end(), partLabels[i].begin(), partLabels[i].end());
        } else {
            clusters.push_back(g);
            labels_.push_back(partLabels[i]);
        }
    }
    // Quantification schedule: each variable of Q right after its last cluster.
    int maxVar = 0;
    for (int v : quantified_) maxVar = std::max(maxVar, v);
    std::vector<bool> isQ(maxVar + 1, false);
    for (int v : quantified_) isQ[v] = true;
    std::vector<int> last(maxVar + 1, -1);
    for (size_t k = 0; k < clusters.size(); ++k)
        for (int v : supportVars(clusters[k]))
            if (v <= maxVar && isQ[v]) last[v] = static_cast<int>(k);
    std::vector<std::vector<int>> q(clusters.size());
    std::vector<int> first;
    for (int v : quantified_) (last[v] < 0 ? first : q[last[v]]).push_back(v);
    quantifyFirst_ = makeCube(first);
    clusters_.clear();
    for (size_t k = 0; k < clusters.size(); ++k) clusters_.push_back({clusters[k], makeCube(q[k])});
}

bool PartitionedRelation::recluster() {
    if (clusters_.size() < 2) return false;
    std::vector<BF> parts;
    for (const auto &c : clusters_) parts.push_back(c.rel);
    std::vector<std::vector<int>> partLabels = labels_;
    size_t before = clusters_.size();
    merge(parts, partLabels);
    return clusters_.size() < before;
}

BF PartitionedRelation::andExists(const BF &T) const {
    BF acc = quantifyFirst_.isTrue() ? T : T.exists(quantifyFirst_);
    for (const auto &c : clusters_) acc = c.rel.andExists(acc, c.quantifyAfter);
    return acc;
}

BF PartitionedRelation::impliesForall(const BF &E) const {
    BF acc = quantifyFirst_.isTrue() ? E : E.forall(quantifyFirst_);
    for (const auto &c : clusters_) acc = c.rel.impliesForall(acc, c.quantifyAfter);
    return acc;
}

BF PartitionedRelation::conjunction() const {
    BF r = BF::t();
    for (const auto &c : clusters_) {
        bddSafePoint();
        r &= c.rel;
    }
    return r;
}

std::vector<int> PartitionedRelation::clusterSizes() const {
    std::vector<int> r;
    for (const auto &c : clusters_) r.push_back(c.rel.nodeCount());
    return r;
}

long PartitionedRelation::sharedNodes() const {
    if (clusters_.empty()) return 1;
    std::vector<BDD> roots;
    for (const auto &c : clusters_) roots.push_back(c.rel.raw());
    return bdd_anodecount(roots.data(), static_cast<int>(roots.size()));
}
