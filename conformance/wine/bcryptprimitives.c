/* Test-only stand-in for Windows' bcryptprimitives.dll, which Debian's Wine 8.0 lacks and
 * which Rust's standard library (1.78 and later) imports for ProcessPrng on every Windows 10+.
 * scripts/test-platforms builds it into the Wine prefix of the tests; it is never shipped, and
 * the FMUs' DLLs are the same with or without it. ProcessPrng fills the buffer from the
 * system's random generator (RtlGenRandom, advapi32's SystemFunction036) and cannot fail. */
#include <windows.h>

BOOLEAN WINAPI SystemFunction036(PVOID buffer, ULONG length);

__declspec(dllexport) BOOL WINAPI ProcessPrng(PBYTE data, SIZE_T length)
{
    while (length > 0) {
        ULONG chunk = length > 0x40000000 ? 0x40000000 : (ULONG)length;
        if (!SystemFunction036(data, chunk))
            return FALSE;
        data += chunk;
        length -= chunk;
    }
    return TRUE;
}
