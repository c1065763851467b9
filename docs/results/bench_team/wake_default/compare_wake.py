import json, statistics as st, sys
from scipy.stats import wilcoxon
def rows(p, robots, strat='percolator'):
    out={}
    for l in open(p):
        r=json.loads(l); c=r['config']
        if c['robots']==robots and c['strategy']==strat and (robots==1 or c.get('coordination')=='utility_reduction') and c.get('comm','unlimited')=='unlimited' and c.get('lone_start', None) is None:
            out[(c['family'],r['seed'])]=r
    return out
base='docs/results/bench_team/size25_rotate/runs.jsonl'
b=rows(base,3); a=rows(sys.argv[1],3); lone=rows(base,1)
T=lambda r: r['result']['time_to_victim'] if r['result']['success'] else 600.0
fams=sorted({k[0] for k in a})
allk=[]
print("| family | pairs | time off / on, median of pairs (p) | median t off / on (s) | redundant off -> on (p) | 1 -> 3 off / on | lone pairs |")
print("|---|---|---|---|---|---|---|")
for f in fams+['pooled']:
    ks=[k for k in a if k in b and (f=='pooled' or k[0]==f)]
    d=[T(b[k])-T(a[k]) for k in ks if abs(T(b[k])-T(a[k]))>1e-9]
    p=wilcoxon(d).pvalue if d else float('nan')
    rd=[b[k]['result']['redundant_coverage']-a[k]['result']['redundant_coverage'] for k in ks if abs(b[k]['result']['redundant_coverage']-a[k]['result']['redundant_coverage'])>1e-9]
    pr=wilcoxon(rd).pvalue if rd else float('nan')
    lk=[k for k in ks if k in lone]
    sp_b=st.median(T(lone[k])/T(b[k]) for k in lk) if lk else float('nan')
    sp_a=st.median(T(lone[k])/T(a[k]) for k in lk) if lk else float('nan')
    print(f"| {f} | {len(ks)} | {st.median(T(b[k])/T(a[k]) for k in ks):.2f} ({p:.3g}; {len(d)} differ) | {st.median(T(b[k]) for k in ks):.0f} / {st.median(T(a[k]) for k in ks):.0f} | {st.median(b[k]['result']['redundant_coverage'] for k in ks):.0%} -> {st.median(a[k]['result']['redundant_coverage'] for k in ks):.0%} ({pr:.2g}) | {sp_b:.2f} / {sp_a:.2f} | {len(lk)} |")
