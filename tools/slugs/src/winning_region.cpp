// --winning-region FILE: W as a single-root DDDMP file over the unprimed variables,
// variable names in the header (upstream slugs has no such output).
#include "features.hpp"

#include "dddmp.hpp"

#include <stdexcept>

void writeWinningRegion(const Run &run, const std::string &path) {
    const VarManager &vm = run.spec.vars;
    DddmpVars dv;
    for (int d = 0; d < vm.numPairs(); ++d) {
        dv.names.push_back(vm.decls[d].name);
        dv.bddVar.push_back(VarManager::unprimedVar(d));
    }
    OutputFile out(path);
    if (!writeDddmp(out.get(), run.W, dv, true))
        throw std::runtime_error("Error: could not write the winning region to '" + path + "'.");
    out.commit("the winning region");
}
