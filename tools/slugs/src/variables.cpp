#include "variables.hpp"

std::string VarManager::bddVarName(int v) const {
    int d = v / 2;
    if (d < numPairs()) return decls[d].name + ((v % 2) ? "'" : "");
    return "_extra" + std::to_string(v);
}

std::vector<int> VarManager::unprimedVars() const {
    std::vector<int> r;
    for (int d = 0; d < numPairs(); ++d) r.push_back(unprimedVar(d));
    return r;
}

std::vector<int> VarManager::inputVars(bool primed) const {
    std::vector<int> r;
    for (int d = 0; d < numPairs(); ++d)
        if (decls[d].input) r.push_back(primed ? primedVar(d) : unprimedVar(d));
    return r;
}

std::vector<int> VarManager::outputVars(bool primed) const {
    std::vector<int> r;
    for (int d = 0; d < numPairs(); ++d)
        if (!decls[d].input) r.push_back(primed ? primedVar(d) : unprimedVar(d));
    return r;
}

void VarManager::setupBdd() {
    cubeInputs = makeCube(inputVars(false));
    cubeOutputs = makeCube(outputVars(false));
    cubePrimedInputs = makeCube(inputVars(true));
    cubePrimedOutputs = makeCube(outputVars(true));
    cubeUnprimed = cubeInputs & cubeOutputs;
    cubePrimed = cubePrimedInputs & cubePrimedOutputs;
    primePair = bdd_newpair();
    unprimePair = bdd_newpair();
    for (int d = 0; d < numPairs(); ++d) {
        bdd_setpair(primePair, unprimedVar(d), primedVar(d));
        bdd_setpair(unprimePair, primedVar(d), unprimedVar(d));
    }
}
