// Variable manager: the declared inputs and outputs, their primed copies and the BDD
// variable indices.  Declaration k (inputs and outputs in file order) gets BDD variable 2k
// for `v` and 2k+1 for `v'`, so each bit starts next to its primed copy (upstream's creation
// order: v, v', ...).  Extra variables (goal counters of a strategy) come after them.
#pragma once
#include "bddwrap.hpp"

#include <map>
#include <string>
#include <vector>

struct Declared {
    std::string name;
    bool input;  // [INPUT] or [OUTPUT]
    int line;
};

class VarManager {
public:
    std::vector<Declared> decls;           // in declaration order
    std::map<std::string, int> byName;     // name -> declaration index

    int numPairs() const { return static_cast<int>(decls.size()); }
    static int unprimedVar(int decl) { return 2 * decl; }
    static int primedVar(int decl) { return 2 * decl + 1; }
    // Name of BDD variable `v` (with a trailing ' for primed ones).
    std::string bddVarName(int v) const;

    // Call once BuDDy is running.
    void setupBdd();
    BF cubeInputs, cubeOutputs, cubeUnprimed;       // unprimed
    BF cubePrimedInputs, cubePrimedOutputs, cubePrimed;
    bddPair *primePair = nullptr;    // v -> v'
    bddPair *unprimePair = nullptr;  // v' -> v

    BF prime(const BF &f) const { return f.replace(primePair); }
    BF unprime(const BF &f) const { return f.replace(unprimePair); }
    std::vector<int> unprimedVars() const;
    std::vector<int> inputVars(bool primed) const;
    std::vector<int> outputVars(bool primed) const;
};
