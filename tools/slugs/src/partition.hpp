// A conjunctively partitioned transition relation with early quantification.
//
// R = c_1 & ... & c_m (the lines of ENV_TRANS or SYS_TRANS, each one conjunct) is kept as a
// list of clusters instead of one BDD, and the quantified variables Q (the primed inputs x'
// or the primed outputs y') are eliminated as early as the clusters allow (Burch, Clarke and
// Long, "Symbolic model checking with partitioned transition relations", VLSI 1991; Ranjan,
// Aziz, Brayton, Plessier and Pixley, "Efficient BDD algorithms for FSM synthesis and
// verification", IWLS 1995):
//
//   exists Q. R & T        = exists Q_m. c_m & ( ... exists Q_1. c_1 & (exists Q_0. T))
//   forall Q. (R -> E)     = forall Q_m. c_m -> ( ... forall Q_1. c_1 -> (forall Q_0. E))
//
// where clusters are applied in schedule order 1..m, Q_k holds the variables of Q whose last
// occurrence in that order is cluster k, and Q_0 those in no cluster.  Both identities hold
// because a variable may be moved past a conjunct (an implication's premise) that does not
// mention it.  Each step is one relational product (bdd_appex / bdd_appall).
//
// Schedule (the order of the conjuncts), greedily: next the remaining conjunct whose support
// holds the most variables of Q that no other remaining conjunct mentions (they are
// eliminated right after it); among equals, the one that brings in the fewest variables the
// product does not depend on yet (the operand is assumed to depend on given variables: the
// primed ones for exists y', all but y' for forall x'); then file order.  So a constraint
// on (y', x') that shares y' with a move relation over (y, y') comes before it (its
// conjunction with the operand adds no variable), and a conjunct without y' comes after
// the ones that eliminate y'.  Clusters: consecutive conjuncts of the schedule conjoined
// while the cluster stays within a node budget (a conjunct over the budget stays alone).
#pragma once
#include "bddwrap.hpp"

#include <vector>

class PartitionedRelation {
public:
    PartitionedRelation() = default;
    // `conjuncts` in file order; `quantified`: BDD variable indices of Q; `operand`: the
    // variables T or E is assumed to depend on (for the schedule only).  clusterNodes = 0
    // keeps every conjunct alone; a huge budget gives one cluster.
    // `labels[i]` names conjunct i (its line number) in clusterLabels().
    // sharedNodes > 0: the budget where some variable of Q is shared, i.e. occurs in at least
    // 8 of the conjuncts and in half of them (the error inputs of a factory line occur in
    // every task line, so they are quantified only after the last cluster and every product
    // of the chain carries the case split over their values: fewer, larger clusters carry it
    // through fewer products; docs/native-solver.md, "The factory family").
    PartitionedRelation(const std::vector<BF> &conjuncts, const std::vector<int> &quantified,
                        const std::vector<int> &operand, long clusterNodes,
                        const std::vector<int> &labels = {}, long sharedNodes = 0);

    int sharedVariables() const { return shared_; }  // how many variables of Q are shared
    long budget() const { return budget_; }

    BF andExists(const BF &T) const;       // exists Q. R & T
    BF impliesForall(const BF &E) const;   // forall Q. (R -> E)
    BF conjunction() const;                // R itself

    // Merge neighbouring clusters that now fit the budget together (after a reordering
    // has shrunk them); true when the clusters changed.
    bool recluster();

    std::vector<int> clusterSizes() const;  // node count of each cluster, schedule order
    // Labels of the conjuncts in each cluster, schedule order.
    const std::vector<std::vector<int>> &clusterLabels() const { return labels_; }
    long sharedNodes() const;               // nodes of all clusters together (shared once)
    int conjuncts() const { return conjuncts_; }

private:
    struct Cluster {
        BF rel;
        BF quantifyAfter;  // Q_k
    };
    void merge(const std::vector<BF> &parts, const std::vector<std::vector<int>> &partLabels);
    std::vector<int> quantified_;
    long budget_ = 0;
    std::vector<Cluster> clusters_;
    std::vector<std::vector<int>> labels_;
    BF quantifyFirst_ = BF::t();  // Q_0
    int conjuncts_ = 0;
    int shared_ = 0;
};
