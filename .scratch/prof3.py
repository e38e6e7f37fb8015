import time, numpy as np
from numba import njit
@njit
def fill(flat, n, u, ux, v, vx):
    for k in range(n):
        flat[2*k] = u + ux*k
        flat[2*k+1] = v + vx*k
@njit
def rows(flat, nrows, rowlen, u, ux, v, vx):
    for r in range(nrows):
        base = r * rowlen * 2
        for k in range(rowlen):
            flat[base + 2*k] = u + ux*k
            flat[base + 2*k+1] = v + vx*k
out = np.zeros(757416*2, np.float32)
fill(out, 757416, 1.0, 0.5, 2.0, 0.25); rows(out, 757416//8, 8, 1.0, .5, 2., .25)
for f, args in ((fill, (757416,)), (rows, (757416//8, 8)), (rows, (757416//30, 30))):
    ts=[]
    for _ in range(20):
        a=time.perf_counter(); f(out, *args, 1.0, 0.5, 2.0, 0.25); ts.append(time.perf_counter()-a)
    print(args, min(ts)*1e3)
