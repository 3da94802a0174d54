<?xml version="1.0"?>
<!-- Lets Drake resolve package://cpg_drake/quadruped.urdf. The package name is
     cpg_drake; the directory is models/ in a checkout, cpg_drake/models/ when
     installed. See cpg_drake.robot.RegisterModelsPackage. -->
<package format="2">
  <name>cpg_drake</name>
  <version>0.1.0</version>
  <description>Robot model of cpg-drake: the 20-DOF quadruped of Tran et al. (IROS 2009).</description>
  <maintainer email="cpg-drake@example.invalid">cpg-drake developers</maintainer>
  <license>BSD-3-Clause</license>
</package>
