/*
 * bc_compiler.h -- compiler hints shared by the kernels.
 *
 * BC_UNROLL asks for full unrolling of the next loop; it is used on loops whose trip count
 * becomes a compile-time constant once a dimension is fixed by a dispatching switch.
 * BC_INLINE forces inlining of the functions those switches specialise.
 */
#ifndef BC_COMPILER_H
#define BC_COMPILER_H

#if defined(__clang__)
#define BC_UNROLL _Pragma("clang loop unroll(full)")
#define BC_INLINE static inline __attribute__((always_inline))
#elif defined(__GNUC__)
#define BC_UNROLL _Pragma("GCC unroll 64")
#define BC_INLINE static inline __attribute__((always_inline))
#else
#define BC_UNROLL
#define BC_INLINE static inline
#endif

/*
 * BC_HOT_CLONES builds a function three times on x86-64 Linux with GCC -- for x86-64-v4 (AVX-512),
 * x86-64-v3 (AVX2) and the baseline -- and picks one at load time (ifunc), so the build flags stay
 * portable.  Multiply-adds are not fused (ISO C mode turns contraction off): the wider vectors
 * change no result, every clone computes the same bits.  Used on the DFN step's hot functions.
 */
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__)
#define BC_HOT_CLONES __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#else
#define BC_HOT_CLONES
#endif

#endif /* BC_COMPILER_H */
