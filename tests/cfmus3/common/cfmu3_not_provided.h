/* The FMI 3.0 functions the C test FMUs of tests/cfmus3/ (Co-Simulation, common/cfmu3.h) and of
 * tests/cfmus3_me/ (Model Exchange, common/cfmu3_me.h) both do not provide: variable dependencies,
 * partial derivatives, clocks, model partitions. Each is refused with fmi3Error and a log message.
 * Included by both headers after their REFUSE macro (the including header defines Instance,
 * logmsg and REFUSE). */
#ifndef CFMU3_NOT_PROVIDED_H
#define CFMU3_NOT_PROVIDED_H

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference vr, size_t *n) {
    (void)vr; (void)n; REFUSE("fmi3GetNumberOfVariableDependencies", "not provided");
}
fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent, size_t e1[],
                                       fmi3ValueReference independents[], size_t e2[],
                                       fmi3DependencyKind kinds[], size_t n) {
    (void)dependent; (void)e1; (void)independents; (void)e2; (void)kinds; (void)n;
    REFUSE("fmi3GetVariableDependencies", "not provided");
}
fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference u[], size_t nu,
                                        const fmi3ValueReference k[], size_t nk, const fmi3Float64 seed[],
                                        size_t ns, fmi3Float64 sens[], size_t nsens) {
    (void)u; (void)nu; (void)k; (void)nk; (void)seed; (void)ns; (void)sens; (void)nsens;
    REFUSE("fmi3GetDirectionalDerivative", "providesDirectionalDerivatives is false");
}
fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference u[], size_t nu,
                                    const fmi3ValueReference k[], size_t nk, const fmi3Float64 seed[],
                                    size_t ns, fmi3Float64 sens[], size_t nsens) {
    (void)u; (void)nu; (void)k; (void)nk; (void)seed; (void)ns; (void)sens; (void)nsens;
    REFUSE("fmi3GetAdjointDerivative", "providesAdjointDerivatives is false");
}
fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3Clock v[]) {
    (void)vr; (void)n; (void)v; REFUSE("fmi3GetClock", "no clocks");
}
fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3Clock v[]) {
    (void)vr; (void)n; (void)v; REFUSE("fmi3SetClock", "no clocks");
}
fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                  fmi3Float64 iv[], fmi3IntervalQualifier q[]) {
    (void)vr; (void)n; (void)iv; (void)q; REFUSE("fmi3GetIntervalDecimal", "no clocks");
}
fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                   fmi3UInt64 c[], fmi3UInt64 r[], fmi3IntervalQualifier q[]) {
    (void)vr; (void)n; (void)c; (void)r; (void)q; REFUSE("fmi3GetIntervalFraction", "no clocks");
}
fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3Float64 s[]) {
    (void)vr; (void)n; (void)s; REFUSE("fmi3GetShiftDecimal", "no clocks");
}
fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                fmi3UInt64 c[], fmi3UInt64 r[]) {
    (void)vr; (void)n; (void)c; (void)r; REFUSE("fmi3GetShiftFraction", "no clocks");
}
fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                  const fmi3Float64 iv[]) {
    (void)vr; (void)n; (void)iv; REFUSE("fmi3SetIntervalDecimal", "no clocks");
}
fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                   const fmi3UInt64 c[], const fmi3UInt64 r[]) {
    (void)vr; (void)n; (void)c; (void)r; REFUSE("fmi3SetIntervalFraction", "no clocks");
}
fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                               const fmi3Float64 s[]) {
    (void)vr; (void)n; (void)s; REFUSE("fmi3SetShiftDecimal", "no clocks");
}
fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                const fmi3UInt64 c[], const fmi3UInt64 r[]) {
    (void)vr; (void)n; (void)c; (void)r; REFUSE("fmi3SetShiftFraction", "no clocks");
}
fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clock, fmi3Float64 t) {
    (void)clock; (void)t; REFUSE("fmi3ActivateModelPartition", "no Scheduled Execution interface");
}

#endif
