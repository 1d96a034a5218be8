# The public UWB dataset: conversion and scoring against ground truth.
wirepose_add_library(realdata DEPS wirepose::estimator wirepose::io)
