# Plots nae-task-eval output (sweep mode): selected gain and N_correct/N_init per case and metric.
# usage: /usr/bin/python3 docs/plot_task_eval.py TASK_EVAL_OUTPUT.txt OUT.png
import sys,re
import matplotlib
matplotlib.use('Agg')
import matplotlib.pyplot as plt
import numpy as np
cases=[];cur=None
for line in open(sys.argv[1]):
    if line.startswith('## ') and not line.startswith('## Summary'):
        cur={'name':line.split()[1],'rows':{}}; cases.append(cur); continue
    if line.startswith('## Summary'): cur=None; continue
    if cur is not None:
        f=line.split()
        if len(f)>=10 and f[0]!='method': cur['rows'][f[0]]=f
methods=[m for m in cases[0]['rows'] if m!='noise-aware-robust']
x=np.arange(len(cases)); w=0.8/len(methods)
fig,ax=plt.subplots(2,1,figsize=(12,6.5),sharex=True)
for i,m in enumerate(methods):
    g=[float(c['rows'][m][1]) for c in cases]; q=[float(c['rows'][m][7]) for c in cases]
    ax[0].bar(x+(i-len(methods)/2+0.5)*w,g,w,label=m)
    ax[1].bar(x+(i-len(methods)/2+0.5)*w,q,w,label=m)
ax[0].set_ylabel('selected gain (dB)'); ax[1].set_ylabel('N_correct / N_init')
ax[1].set_xticks(x); ax[1].set_xticklabels([c['name'] for c in cases],rotation=30,ha='right',fontsize=8)
ax[0].legend(ncol=7,fontsize=8,loc='upper center'); ax[0].set_ylim(0,31); ax[1].set_ylim(0,1.02)
ax[0].set_title('nae-task-eval: setting each metric selects from its sweep, and ORB correct-match ratio there')
fig.tight_layout(); fig.savefig(sys.argv[2],dpi=90)
