#include "dddmp.hpp"

#include <algorithm>
#include <map>
#include <tuple>
#include <unordered_map>

namespace {

struct Canon {
    std::unordered_map<int, int> fileIndexOfBddVar;
    std::unordered_map<BDD, long> ref;                         // BuDDy node -> signed DDDMP id
    std::map<std::tuple<int, long, long>, long> unique;       // (file var, then, else) -> id
    std::vector<std::tuple<int, long, long>> nodes;           // id-2 -> (file var, then, else)
    bool ok = true;

    long visit(BDD n) {
        if (n == bddtrue) return 1;
        if (n == bddfalse) return -1;
        auto it = ref.find(n);
        if (it != ref.end()) return it->second;
        auto fv = fileIndexOfBddVar.find(bdd_var(n));
        if (fv == fileIndexOfBddVar.end()) {
            ok = false;
            return 1;
        }
        long h = visit(bdd_high(n));
        long l = visit(bdd_low(n));
        long sign = 1;
        if (h < 0) {
            h = -h;
            l = -l;
            sign = -1;
        }
        auto key = std::make_tuple(fv->second, h, l);
        auto u = unique.find(key);
        long id;
        if (u != unique.end()) {
            id = u->second;
        } else {
            nodes.push_back(key);
            id = static_cast<long>(nodes.size()) + 1;
            unique[key] = id;
        }
        ref[n] = sign * id;
        return sign * id;
    }
};

}  // namespace

bool writeDddmp(std::FILE *out, const BF &root, const DddmpVars &vars, bool varinfoNames,
                const std::vector<std::string> &commentLines) {
    Canon c;
    int nv = static_cast<int>(vars.names.size());
    for (int i = 0; i < nv; ++i) c.fileIndexOfBddVar[vars.bddVar[i]] = i;
    long rootId = c.visit(root.raw());
    if (!c.ok) return false;

    // Levels inside the file: the rank of each listed variable's current BuDDy level.
    std::vector<int> byLevel(nv);
    for (int i = 0; i < nv; ++i) byLevel[i] = i;
    std::sort(byLevel.begin(), byLevel.end(),
              [&](int a, int b) { return bdd_var2level(vars.bddVar[a]) < bdd_var2level(vars.bddVar[b]); });
    std::vector<int> fileLevel(nv);
    for (int l = 0; l < nv; ++l) fileLevel[byLevel[l]] = l;

    std::vector<bool> inSupport(nv, false);
    for (const auto &n : c.nodes) inSupport[std::get<0>(n)] = true;
    std::vector<int> supp;  // by index
    for (int i = 0; i < nv; ++i)
        if (inSupport[i]) supp.push_back(i);
    std::vector<int> suppByLevel = supp;
    std::sort(suppByLevel.begin(), suppByLevel.end(),
              [&](int a, int b) { return fileLevel[a] < fileLevel[b]; });
    std::vector<int> suppPos(nv, -1);
    for (size_t p = 0; p < suppByLevel.size(); ++p) suppPos[suppByLevel[p]] = static_cast<int>(p);

    for (const auto &l : commentLines) std::fprintf(out, "%s\n", l.c_str());
    std::fprintf(out, ".ver DDDMP-2.0\n.mode A\n.varinfo %d\n", varinfoNames ? 3 : 0);
    std::fprintf(out, ".nnodes %zu\n.nvars %d\n.nsuppvars %zu\n", c.nodes.size() + 1, nv, supp.size());
    std::fprintf(out, ".suppvarnames");
    for (int i : supp) std::fprintf(out, " %s", vars.names[i].c_str());
    std::fprintf(out, "\n.orderedvarnames");
    for (int l = 0; l < nv; ++l) std::fprintf(out, " %s", vars.names[byLevel[l]].c_str());
    std::fprintf(out, "\n.ids");
    for (int i : supp) std::fprintf(out, " %d", i);
    std::fprintf(out, "\n.permids");
    for (int i : supp) std::fprintf(out, " %d", fileLevel[i]);
    std::fprintf(out, "\n.nroots 1\n.rootids %ld\n.nodes\n1 T 1 0 0\n", rootId);
    for (size_t k = 0; k < c.nodes.size(); ++k) {
        int v;
        long t, e;
        std::tie(v, t, e) = c.nodes[k];
        if (varinfoNames)
            std::fprintf(out, "%zu %s %d %ld %ld\n", k + 2, vars.names[v].c_str(), suppPos[v], t, e);
        else
            std::fprintf(out, "%zu %d %d %ld %ld\n", k + 2, v, suppPos[v], t, e);
    }
    std::fprintf(out, ".end\n");
    return std::ferror(out) == 0;
}
