"""Figure: Welch spectra (in input-shaft orders) healthy vs broken, per channel, loads 0/40/80."""
import numpy as np, json, sys, os
import matplotlib; matplotlib.use('Agg'); import matplotlib.pyplot as plt
from scipy import signal
out = sys.argv[1] if len(sys.argv) > 1 else 'results/figs'
est = json.load(open(os.path.join(os.path.dirname(out), 'estimates.json')))
fig, ax = plt.subplots(4, 1, figsize=(14, 12), sharex=True)
for c in range(4):
    for L, ls in ((0, '-'), (40, '--'), (80, ':')):
        for cond, col in (('h', 'C0'), ('b', 'C3')):
            a = np.load(f'cache/{cond}30hz{L}.npy')[:, c]
            f, P = signal.welch(a - a.mean(), nperseg=8192)
            ax[c].semilogy(f * est[f'{cond}30hz{L}']['P_in'], P, ls, color=col, lw=0.6, label=f'{cond} {L}%')
    ax[c].set_title(f'a{c+1} Welch PSD (x axis: orders of the input shaft; mesh 1 = 32, mesh 2 = 16)')
    for o in (16, 32, 64, 96, 128):
        ax[c].axvline(o, color='k', lw=0.4)
ax[0].legend(ncol=6, fontsize=7)
ax[-1].set_xlim(0, 216); ax[-1].set_xlabel('order')
fig.tight_layout(); fig.savefig(os.path.join(out, 'spectra_orders.png'), dpi=70)
