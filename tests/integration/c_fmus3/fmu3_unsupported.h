/* The FMI 3.0 functions the test FMUs do not offer: each logs "<function>: not supported"
 * and returns fmi3Error. Written from the prototypes of fmpy's fmi3FunctionTypes.h (one
 * definition per fmi3...TYPE that fmu3_common.h does not implement). */
#ifndef FMU3_UNSUPPORTED_H
#define FMU3_UNSUPPORTED_H

fmi3Status fmi3EnterEventMode(
        fmi3Instance instance) {
    return unsupported(instance, "fmi3EnterEventMode");
}

fmi3Status fmi3GetClock(
        fmi3Instance instance,
        const fmi3ValueReference valueReferences[],
        size_t nValueReferences,
        fmi3Clock values[]) {
    return unsupported(instance, "fmi3GetClock");
}

fmi3Status fmi3SetClock(
        fmi3Instance instance,
        const fmi3ValueReference valueReferences[],
        size_t nValueReferences,
        const fmi3Clock values[]) {
    return unsupported(instance, "fmi3SetClock");
}

fmi3Status fmi3GetNumberOfVariableDependencies(
        fmi3Instance instance,
        fmi3ValueReference valueReference,
        size_t* nDependencies) {
    return unsupported(instance, "fmi3GetNumberOfVariableDependencies");
}

fmi3Status fmi3GetVariableDependencies(
        fmi3Instance instance,
        fmi3ValueReference dependent,
        size_t elementIndicesOfDependent[],
        fmi3ValueReference independents[],
        size_t elementIndicesOfIndependents[],
        fmi3DependencyKind dependencyKinds[],
        size_t nDependencies) {
    return unsupported(instance, "fmi3GetVariableDependencies");
}

fmi3Status fmi3GetFMUState(
        fmi3Instance instance,
        fmi3FMUState* FMUState) {
    return unsupported(instance, "fmi3GetFMUState");
}

fmi3Status fmi3SetFMUState(
        fmi3Instance instance,
        fmi3FMUState FMUState) {
    return unsupported(instance, "fmi3SetFMUState");
}

fmi3Status fmi3FreeFMUState(
        fmi3Instance instance,
        fmi3FMUState* FMUState) {
    return unsupported(instance, "fmi3FreeFMUState");
}

fmi3Status fmi3SerializedFMUStateSize(
        fmi3Instance instance,
        fmi3FMUState FMUState,
        size_t* size) {
    return unsupported(instance, "fmi3SerializedFMUStateSize");
}

fmi3Status fmi3SerializeFMUState(
        fmi3Instance instance,
        fmi3FMUState FMUState,
        fmi3Byte serializedState[],
        size_t size) {
    return unsupported(instance, "fmi3SerializeFMUState");
}

fmi3Status fmi3DeserializeFMUState(
        fmi3Instance instance,
        const fmi3Byte serializedState[],
        size_t size,
        fmi3FMUState* FMUState) {
    return unsupported(instance, "fmi3DeserializeFMUState");
}

fmi3Status fmi3GetDirectionalDerivative(
        fmi3Instance instance,
        const fmi3ValueReference unknowns[],
        size_t nUnknowns,
        const fmi3ValueReference knowns[],
        size_t nKnowns,
        const fmi3Float64 seed[],
        size_t nSeed,
        fmi3Float64 sensitivity[],
        size_t nSensitivity) {
    return unsupported(instance, "fmi3GetDirectionalDerivative");
}

fmi3Status fmi3GetAdjointDerivative(
        fmi3Instance instance,
        const fmi3ValueReference unknowns[],
        size_t nUnknowns,
        const fmi3ValueReference knowns[],
        size_t nKnowns,
        const fmi3Float64 seed[],
        size_t nSeed,
        fmi3Float64 sensitivity[],
        size_t nSensitivity) {
    return unsupported(instance, "fmi3GetAdjointDerivative");
}

fmi3Status fmi3GetIntervalDecimal(
        fmi3Instance instance,
        const fmi3ValueReference valueReferences[],
        size_t nValueReferences,
        fmi3Float64 intervals[],
        fmi3IntervalQualifier qualifiers[]) {
    return unsupported(instance, "fmi3GetIntervalDecimal");
}

fmi3Status fmi3GetIntervalFraction(
        fmi3Instance instance,
        const fmi3ValueReference valueReferences[],
        size_t nValueReferences,
        fmi3UInt64 counters[],
        fmi3UInt64 resolutions[],
        fmi3IntervalQualifier qualifiers[]) {
    return unsupported(instance, "fmi3GetIntervalFraction");
}

fmi3Status fmi3GetShiftDecimal(
        fmi3Instance instance,
        const fmi3ValueReference valueReferences[],
        size_t nValueReferences,
        fmi3Float64 shifts[]) {
    return unsupported(instance, "fmi3GetShiftDecimal");
}

fmi3Status fmi3GetShiftFraction(
        fmi3Instance instance,
        const fmi3ValueReference valueReferences[],
        size_t nValueReferences,
        fmi3UInt64 counters[],
        fmi3UInt64 resolutions[]) {
    return unsupported(instance, "fmi3GetShiftFraction");
}

fmi3Status fmi3SetIntervalDecimal(
        fmi3Instance instance,
        const fmi3ValueReference valueReferences[],
        size_t nValueReferences,
        const fmi3Float64 intervals[]) {
    return unsupported(instance, "fmi3SetIntervalDecimal");
}

fmi3Status fmi3SetIntervalFraction(
        fmi3Instance instance,
        const fmi3ValueReference valueReferences[],
        size_t nValueReferences,
        const fmi3UInt64 counters[],
        const fmi3UInt64 resolutions[]) {
    return unsupported(instance, "fmi3SetIntervalFraction");
}

fmi3Status fmi3SetShiftDecimal(
        fmi3Instance instance,
        const fmi3ValueReference valueReferences[],
        size_t nValueReferences,
        const fmi3Float64 shifts[]) {
    return unsupported(instance, "fmi3SetShiftDecimal");
}

fmi3Status fmi3SetShiftFraction(
        fmi3Instance instance,
        const fmi3ValueReference valueReferences[],
        size_t nValueReferences,
        const fmi3UInt64 counters[],
        const fmi3UInt64 resolutions[]) {
    return unsupported(instance, "fmi3SetShiftFraction");
}

fmi3Status fmi3EvaluateDiscreteStates(
        fmi3Instance instance) {
    return unsupported(instance, "fmi3EvaluateDiscreteStates");
}

fmi3Status fmi3UpdateDiscreteStates(
        fmi3Instance instance,
        fmi3Boolean* discreteStatesNeedUpdate,
        fmi3Boolean* terminateSimulation,
        fmi3Boolean* nominalsOfContinuousStatesChanged,
        fmi3Boolean* valuesOfContinuousStatesChanged,
        fmi3Boolean* nextEventTimeDefined,
        fmi3Float64* nextEventTime) {
    return unsupported(instance, "fmi3UpdateDiscreteStates");
}

fmi3Status fmi3EnterContinuousTimeMode(
        fmi3Instance instance) {
    return unsupported(instance, "fmi3EnterContinuousTimeMode");
}

fmi3Status fmi3CompletedIntegratorStep(
        fmi3Instance instance,
        fmi3Boolean noSetFMUStatePriorToCurrentPoint,
        fmi3Boolean* enterEventMode,
        fmi3Boolean* terminateSimulation) {
    return unsupported(instance, "fmi3CompletedIntegratorStep");
}

fmi3Status fmi3SetTime(
        fmi3Instance instance,
        fmi3Float64 time) {
    return unsupported(instance, "fmi3SetTime");
}

fmi3Status fmi3SetContinuousStates(
        fmi3Instance instance,
        const fmi3Float64 continuousStates[],
        size_t nContinuousStates) {
    return unsupported(instance, "fmi3SetContinuousStates");
}

fmi3Status fmi3GetContinuousStateDerivatives(
        fmi3Instance instance,
        fmi3Float64 derivatives[],
        size_t nContinuousStates) {
    return unsupported(instance, "fmi3GetContinuousStateDerivatives");
}

fmi3Status fmi3GetEventIndicators(
        fmi3Instance instance,
        fmi3Float64 eventIndicators[],
        size_t nEventIndicators) {
    return unsupported(instance, "fmi3GetEventIndicators");
}

fmi3Status fmi3GetContinuousStates(
        fmi3Instance instance,
        fmi3Float64 continuousStates[],
        size_t nContinuousStates) {
    return unsupported(instance, "fmi3GetContinuousStates");
}

fmi3Status fmi3GetNominalsOfContinuousStates(
        fmi3Instance instance,
        fmi3Float64 nominals[],
        size_t nContinuousStates) {
    return unsupported(instance, "fmi3GetNominalsOfContinuousStates");
}

fmi3Status fmi3GetNumberOfEventIndicators(
        fmi3Instance instance,
        size_t* nEventIndicators) {
    return unsupported(instance, "fmi3GetNumberOfEventIndicators");
}

fmi3Status fmi3GetNumberOfContinuousStates(
        fmi3Instance instance,
        size_t* nContinuousStates) {
    return unsupported(instance, "fmi3GetNumberOfContinuousStates");
}

fmi3Status fmi3GetOutputDerivatives(
        fmi3Instance instance,
        const fmi3ValueReference valueReferences[],
        size_t nValueReferences,
        const fmi3Int32 orders[],
        fmi3Float64 values[],
        size_t nValues) {
    return unsupported(instance, "fmi3GetOutputDerivatives");
}

fmi3Status fmi3ActivateModelPartition(
        fmi3Instance instance,
        fmi3ValueReference clockReference,
        fmi3Float64 activationTime) {
    return unsupported(instance, "fmi3ActivateModelPartition");
}

#endif
