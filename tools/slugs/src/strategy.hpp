// Strategy construction shared by the symbolic and explicit strategy outputs.
//
// For goal j the layers of mu Y at Z = W are Y_0 = false, Y_1, ..., and X_{k,i} is the nu X
// fixpoint of layer k for assumption i.  The system's moves (relations over v, x', y'):
//   goal_j = rho_s & G_j & W'                      (reaches the goal: switch to goal j+1)
//   rest_j = for (k, i) in order, the first applicable of
//            rho_s & (Y_{k-1}' | (!A_i & X_{k,i}'))  (lower rank, or stay in X_{k,i} while
//                                                    assumption i is violated)
// "first applicable" is per pair (v, x'), so each position and input gets the lowest
// (k, i) that has a move; then along a play the pair (k, i) never increases, and staying
// at the same (k, i) forever violates A_i.
#pragma once
#include "features.hpp"

struct StrategyRelations {
    int goals = 0;
    std::vector<BF> goal;  // goal_j
    std::vector<BF> rest;  // rest_j restricted to (v, x') pairs without a goal move
};

StrategyRelations buildStrategy(const Run &run);
// Number of goal-counter bits (at least 1) and the BuDDy variable of bit b / of strat_type.
int goalBits(int goals);
int goalBitVar(const VarManager &vm, int b);
int stratTypeVar(const VarManager &vm, int goals);
// Cube over unprimed variables fixing position `values` (declaration order).
BF positionCube(const VarManager &vm, const std::vector<bool> &values, bool primed);
