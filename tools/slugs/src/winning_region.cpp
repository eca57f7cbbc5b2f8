// --winning-region FILE: W as a single-root DDDMP file over the unprimed variables,
// variable names in the header (upstream slugs has no such output).
#include "features.hpp"

#include "dddmp.hpp"

#include <stdexcept>

std::FILE *openOutput(const std::string &path) {
    if (path.empty() || path == "-") return stdout;
    std::FILE *f = std::fopen(path.c_str(), "w");
    if (!f) throw std::runtime_error("Error: cannot open output file '" + path + "' for writing.");
    return f;
}

void writeWinningRegion(const Run &run, const std::string &path) {
    const VarManager &vm = run.spec.vars;
    DddmpVars dv;
    for (int d = 0; d < vm.numPairs(); ++d) {
        dv.names.push_back(vm.decls[d].name);
        dv.bddVar.push_back(VarManager::unprimedVar(d));
    }
    std::FILE *f = openOutput(path);
    bool ok = writeDddmp(f, run.W, dv, true);
    if (f != stdout) ok = (std::fclose(f) == 0) && ok;
    if (!ok) throw std::runtime_error("Error: could not write the winning region to '" + path + "'.");
}
