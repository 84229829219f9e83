/* Preloaded into a training process on the mkl-isa product path (td3core/products.py).
 *
 * torch's CPU build links MKL into libtorch_cpu.so, and MKL asks this exported function whether
 * the CPU is Intel's before it dispatches by instruction set; on any other CPU it takes a generic
 * branch. Preloading a definition that answers yes makes MKL choose its kernels by what the CPU
 * can execute (its cpuid feature bits), as it does on an Intel CPU with the same features.
 */
int mkl_serv_intel_cpu_true(void) { return 1; }

/* The marker td3core.products.active() looks up: this library is loaded in the process. */
int td3core_mkl_isa_preloaded(void) { return 1; }
