obstacle_density: dense
obstacles:
  rocks:
  - position: {x: 7.489267672588301, y: 22.843663801574237, z: 1.6058348232756203}
    scale: 0.9035520756445163
  - position: {x: -36.33868097809806, y: 41.79038354458511, z: 1.3869853133006345}
    scale: 1.1287232892501007
  - position: {x: 44.43204366445593, y: -54.65631673807654, z: 1.6772460710798593}
    scale: 0.8111301305783726
  - position: {x: 43.061290136449415, y: -7.000506332343412, z: 1.374730839134411}
    scale: 0.8629039462276458
  - position: {x: 6.9338789163431045, y: -2.061221921062016, z: 1.6205167095411555}
    scale: 0.8404854241526687
  - position: {x: -23.17043945153403, y: 44.01432820787328, z: 1.3812477404259822}
    scale: 0.974465941501695
  - position: {x: 37.12983308147575, y: 48.08543224838408, z: 1.242430105755808}
    scale: 1.0094516629981463
  - position: {x: 14.847086079549172, y: 33.12686271685295, z: 1.117701680439634}
    scale: 0.8383823165397473
  - position: {x: -21.440918384119158, y: -11.448597099383319, z: 1.0871043038615882}
    scale: 1.0292814311473308
  - position: {x: 55.081539382904786, y: 22.925944597567717, z: 1.1009048460630715}
    scale: 0.9617219146644209
  - position: {x: -16.45546997305287, y: 1.0245077168577763, z: 1.7270947178649463}
    scale: 0.7084026582841627
  - position: {x: 57.766678886340515, y: -16.127820432878814, z: 1.3187598336342663}
    scale: 0.9921467594581366
  - position: {x: -40.27299321077656, y: -44.22469878986873, z: 1.3658623277431996}
    scale: 1.1052499029837863
  - position: {x: -4.36881189195833, y: 6.465456018574641, z: 1.039492727609912}
    scale: 1.0349329379789494
  - position: {x: 6.8493865754577925, y: -27.130828807397066, z: 1.33471892699311}
    scale: 1.0571277472898226
  - position: {x: -45.80824590727113, y: -18.266951514703827, z: 1.380071079608451}
    scale: 0.9817173155571568
  - position: {x: 15.787326969879793, y: -13.1878742454547, z: 1.2869811744968334}
    scale: 0.7770599694825151
  - position: {x: -27.658092311016958, y: -1.705236134998225, z: 1.7115129253188262}
    scale: 0.8610399311878189
  - position: {x: -4.7736747741960315, y: -39.56536694277582, z: 1.5157226457922819}
    scale: 0.9888170988733878
  - position: {x: 31.345948267410606, y: -25.081935677136272, z: 1.0436734433185362}
    scale: 1.0093741520280217
  - position: {x: 55.40916079631956, y: 46.319228116799266, z: 1.4332619643834512}
    scale: 1.165519424681701
  - position: {x: 8.338403223046129, y: 12.381598611692036, z: 1.0921499448931162}
    scale: 1.1639689410573482
  - position: {x: -43.51602292572609, y: 53.72027888412521, z: 1.2473106145781359}
    scale: 0.9384271336787298
  - position: {x: 23.060479299947538, y: 25.39814206612631, z: 1.4735058826809877}
    scale: 1.111768917336155
  - position: {x: -19.021281900038048, y: -44.87877392166611, z: 1.4607929082517928}
    scale: 0.8847518153026306
  - position: {x: 29.538139679693373, y: 37.3244678583522, z: 1.2964959219165844}
    scale: 0.7528990584549106
  - position: {x: -38.30403340743893, y: 11.596944981357275, z: 1.1473187772274263}
    scale: 0.9362908009492653
  - position: {x: -11.260341135683582, y: 38.263473256158235, z: 1.3330764696349124}
    scale: 0.9762282109251168
  - position: {x: 18.29880188415087, y: -2.326988146552095, z: 1.4306953839090624}
    scale: 0.8695495855303748
  - position: {x: 39.48912099959733, y: 2.724279238973312, z: 1.4766864400129969}
    scale: 1.0274641976565948
  - position: {x: 3.366890309203143, y: 55.38841678196071, z: 1.3609510220592125}
    scale: 0.739880659355729
  - position: {x: -51.098204846823045, y: -57.48701597694371, z: 0.8934636531286893}
    scale: 0.9778287879733951
  - position: {x: -31.418802830326314, y: 57.23206466421979, z: 1.1502730145380469}
    scale: 0.984416191997973
  - position: {x: -2.1988199081833244, y: 45.29979320351269, z: 1.273890822706347}
    scale: 0.8722161996958927
  - position: {x: -14.204951056440919, y: -20.65079690852425, z: 1.2335459294196494}
    scale: 0.826904652549495
  - position: {x: -31.556834189167496, y: -57.521933386475006, z: 1.466948647136175}
    scale: 1.1384456705740784
  - position: {x: -35.5893631365407, y: -32.13683193764317, z: 1.4972546745275703}
    scale: 0.8597680653568879
  - position: {x: -55.50798216296529, y: -46.80575228742034, z: 1.135540127807498}
    scale: 1.1781454053639802
  - position: {x: -2.5499924713945603, y: 22.759565511759376, z: 1.2012454630482363}
    scale: 1.100190544482655
  - position: {x: -48.26270824978971, y: 9.816118413971711, z: 1.3567111308686568}
    scale: 0.9550351982375282
  trees:
  - position: {x: -24.170398462789937, y: -35.84584296736365, z: 1.4668158891120284}
  - position: {x: -57.2551013613394, y: -21.15202575731798, z: 1.5446170546483324}
  - position: {x: 34.96465336561957, y: 13.210550139482201, z: 1.2887927639702432}
obstacles_flag: true
positions:
- goal: [-60.0, 7.34788079488412e-15, 1.0]
  start: [60.0, 0.0, 1.0]
- goal: [-48.54101966249685, -35.26711513754838, 1.0]
  start: [48.54101966249685, 35.26711513754839, 1.0]
- goal: [-18.541019662496854, -57.06339097770921, 1.0]
  start: [18.541019662496847, 57.06339097770921, 1.0]
- goal: [18.541019662496833, -57.06339097770922, 1.0]
  start: [-18.54101966249684, 57.06339097770922, 1.0]
- goal: [48.54101966249684, -35.2671151375484, 1.0]
  start: [-48.54101966249684, 35.267115137548394, 1.0]
- goal: [60.0, -1.469576158976824e-14, 1.0]
  start: [-60.0, 7.34788079488412e-15, 1.0]
- goal: [48.54101966249685, 35.26711513754837, 1.0]
  start: [-48.54101966249685, -35.26711513754838, 1.0]
- goal: [18.541019662496865, 57.06339097770921, 1.0]
  start: [-18.541019662496854, -57.06339097770921, 1.0]
- goal: [-18.541019662496826, 57.06339097770922, 1.0]
  start: [18.541019662496833, -57.06339097770922, 1.0]
- goal: [-48.541019662496836, 35.2671151375484, 1.0]
  start: [48.54101966249684, -35.2671151375484, 1.0]
terrain: {difficulty: low, is_flat: false, length: 64.5, max_height: 4.8, min_height: 0.0,
  width: 64.5}
terrain_type: rigid
textures:
- center_position: {x: -60.0, y: 60.0, z: 0.0}
  friction: 0.3499169100038502
  index: [0, 0]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -52.0, y: 60.0, z: 0.0}
  friction: 0.4445897931129985
  index: [0, 1]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -44.0, y: 60.0, z: 0.0}
  friction: 0.4258014637127113
  index: [0, 2]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -36.0, y: 60.0, z: 0.0}
  friction: 0.3987869075349457
  index: [0, 3]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -28.0, y: 60.0, z: 0.0}
  friction: 0.4919943866012436
  index: [0, 4]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -20.0, y: 60.0, z: 0.0}
  friction: 0.35736406930453996
  index: [0, 5]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -12.0, y: 60.0, z: 0.0}
  friction: 0.470741334102504
  index: [0, 6]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -4.0, y: 60.0, z: 0.0}
  friction: 0.4518070157823517
  index: [0, 7]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 4.0, y: 60.0, z: 0.0}
  friction: 0.3548991836211627
  index: [0, 8]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 12.0, y: 60.0, z: 0.0}
  friction: 0.40972358081622223
  index: [0, 9]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 20.0, y: 60.0, z: 0.0}
  friction: 0.46933131553423507
  index: [0, 10]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 28.0, y: 60.0, z: 0.0}
  friction: 0.44416602030733654
  index: [0, 11]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 36.0, y: 60.0, z: 0.0}
  friction: 0.4790568455653824
  index: [0, 12]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 44.0, y: 60.0, z: 0.0}
  friction: 0.400568094867141
  index: [0, 13]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 52.0, y: 60.0, z: 0.0}
  friction: 0.3738297693978144
  index: [0, 14]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 60.0, y: 60.0, z: 0.0}
  friction: 0.5293591373065494
  index: [0, 15]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -60.0, y: 52.0, z: 0.0}
  friction: 0.4496030701823305
  index: [1, 0]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -52.0, y: 52.0, z: 0.0}
  friction: 0.392533104168217
  index: [1, 1]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -44.0, y: 52.0, z: 0.0}
  friction: 0.45395344468141496
  index: [1, 2]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -36.0, y: 52.0, z: 0.0}
  friction: 0.5373525912060229
  index: [1, 3]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -28.0, y: 52.0, z: 0.0}
  friction: 0.41324153388647333
  index: [1, 4]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -20.0, y: 52.0, z: 0.0}
  friction: 0.41897964269933274
  index: [1, 5]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -12.0, y: 52.0, z: 0.0}
  friction: 0.4501605654798773
  index: [1, 6]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -4.0, y: 52.0, z: 0.0}
  friction: 0.45326253488037044
  index: [1, 7]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 4.0, y: 52.0, z: 0.0}
  friction: 0.5268596341753341
  index: [1, 8]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 12.0, y: 52.0, z: 0.0}
  friction: 0.42740959032015235
  index: [1, 9]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 20.0, y: 52.0, z: 0.0}
  friction: 0.4256160798080741
  index: [1, 10]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 28.0, y: 52.0, z: 0.0}
  friction: 0.49006929685234435
  index: [1, 11]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 36.0, y: 52.0, z: 0.0}
  friction: 0.36496757642425304
  index: [1, 12]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 44.0, y: 52.0, z: 0.0}
  friction: 0.5340306756121347
  index: [1, 13]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 52.0, y: 52.0, z: 0.0}
  friction: 0.4291628759439415
  index: [1, 14]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 60.0, y: 52.0, z: 0.0}
  friction: 0.4260492879196121
  index: [1, 15]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -60.0, y: 44.0, z: 0.0}
  friction: 0.3932219284734396
  index: [2, 0]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -52.0, y: 44.0, z: 0.0}
  friction: 0.4444696457757951
  index: [2, 1]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -44.0, y: 44.0, z: 0.0}
  friction: 0.32453567883496703
  index: [2, 2]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -36.0, y: 44.0, z: 0.0}
  friction: 0.43064276545695174
  index: [2, 3]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -28.0, y: 44.0, z: 0.0}
  friction: 0.5161790141754942
  index: [2, 4]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -20.0, y: 44.0, z: 0.0}
  friction: 0.49049614725523066
  index: [2, 5]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -12.0, y: 44.0, z: 0.0}
  friction: 0.4015348068011169
  index: [2, 6]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -4.0, y: 44.0, z: 0.0}
  friction: 0.42142101818184663
  index: [2, 7]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 4.0, y: 44.0, z: 0.0}
  friction: 0.4311033253510658
  index: [2, 8]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 12.0, y: 44.0, z: 0.0}
  friction: 0.37991148927944013
  index: [2, 9]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 20.0, y: 44.0, z: 0.0}
  friction: 0.3882745480965804
  index: [2, 10]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 28.0, y: 44.0, z: 0.0}
  friction: 0.500310393038399
  index: [2, 11]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 36.0, y: 44.0, z: 0.0}
  friction: 0.4992364047944223
  index: [2, 12]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 44.0, y: 44.0, z: 0.0}
  friction: 0.46996406248607003
  index: [2, 13]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 52.0, y: 44.0, z: 0.0}
  friction: 0.5254228533084973
  index: [2, 14]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 60.0, y: 44.0, z: 0.0}
  friction: 0.4813565092122338
  index: [2, 15]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -60.0, y: 36.0, z: 0.0}
  friction: 0.47281640285127036
  index: [3, 0]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -52.0, y: 36.0, z: 0.0}
  friction: 0.46879941645960677
  index: [3, 1]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -44.0, y: 36.0, z: 0.0}
  friction: 0.47799230080829647
  index: [3, 2]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -36.0, y: 36.0, z: 0.0}
  friction: 0.516512216847017
  index: [3, 3]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -28.0, y: 36.0, z: 0.0}
  friction: 0.5110585704813255
  index: [3, 4]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -20.0, y: 36.0, z: 0.0}
  friction: 0.416886440251964
  index: [3, 5]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -12.0, y: 36.0, z: 0.0}
  friction: 0.383190924381158
  index: [3, 6]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -4.0, y: 36.0, z: 0.0}
  friction: 0.5051702449574551
  index: [3, 7]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 4.0, y: 36.0, z: 0.0}
  friction: 0.5008696862489391
  index: [3, 8]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 12.0, y: 36.0, z: 0.0}
  friction: 0.494408906815317
  index: [3, 9]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 20.0, y: 36.0, z: 0.0}
  friction: 0.4541647151169466
  index: [3, 10]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 28.0, y: 36.0, z: 0.0}
  friction: 0.42038757792630504
  index: [3, 11]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 36.0, y: 36.0, z: 0.0}
  friction: 0.42559516115329954
  index: [3, 12]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 44.0, y: 36.0, z: 0.0}
  friction: 0.4850334978597708
  index: [3, 13]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 52.0, y: 36.0, z: 0.0}
  friction: 0.45392282696041514
  index: [3, 14]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 60.0, y: 36.0, z: 0.0}
  friction: 0.36779775588987196
  index: [3, 15]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -60.0, y: 28.0, z: 0.0}
  friction: 0.42295872408598645
  index: [4, 0]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -52.0, y: 28.0, z: 0.0}
  friction: 0.2982340053783134
  index: [4, 1]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -44.0, y: 28.0, z: 0.0}
  friction: 0.4837368607879135
  index: [4, 2]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -36.0, y: 28.0, z: 0.0}
  friction: 0.5471906108834732
  index: [4, 3]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -28.0, y: 28.0, z: 0.0}
  friction: 0.47031951495729735
  index: [4, 4]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -20.0, y: 28.0, z: 0.0}
  friction: 0.4694004913071853
  index: [4, 5]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -12.0, y: 28.0, z: 0.0}
  friction: 0.5328327044139589
  index: [4, 6]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -4.0, y: 28.0, z: 0.0}
  friction: 0.40591421446903475
  index: [4, 7]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 4.0, y: 28.0, z: 0.0}
  friction: 0.48707243309906845
  index: [4, 8]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 12.0, y: 28.0, z: 0.0}
  friction: 0.45041958868559084
  index: [4, 9]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 20.0, y: 28.0, z: 0.0}
  friction: 0.4552646684010578
  index: [4, 10]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 28.0, y: 28.0, z: 0.0}
  friction: 0.4189817363232576
  index: [4, 11]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 36.0, y: 28.0, z: 0.0}
  friction: 0.34734798783364973
  index: [4, 12]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 44.0, y: 28.0, z: 0.0}
  friction: 0.4969351436257343
  index: [4, 13]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 52.0, y: 28.0, z: 0.0}
  friction: 0.401015163794339
  index: [4, 14]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 60.0, y: 28.0, z: 0.0}
  friction: 0.5116182236261789
  index: [4, 15]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -60.0, y: 20.0, z: 0.0}
  friction: 0.4745296524341231
  index: [5, 0]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -52.0, y: 20.0, z: 0.0}
  friction: 0.45141026956966585
  index: [5, 1]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -44.0, y: 20.0, z: 0.0}
  friction: 0.35818418065528435
  index: [5, 2]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -36.0, y: 20.0, z: 0.0}
  friction: 0.48079036504400635
  index: [5, 3]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -28.0, y: 20.0, z: 0.0}
  friction: 0.476997834127077
  index: [5, 4]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -20.0, y: 20.0, z: 0.0}
  friction: 0.41099353200438693
  index: [5, 5]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -12.0, y: 20.0, z: 0.0}
  friction: 0.4108239321732043
  index: [5, 6]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -4.0, y: 20.0, z: 0.0}
  friction: 0.4664326523358334
  index: [5, 7]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 4.0, y: 20.0, z: 0.0}
  friction: 0.5080538696518331
  index: [5, 8]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 12.0, y: 20.0, z: 0.0}
  friction: 0.4031295460757105
  index: [5, 9]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 20.0, y: 20.0, z: 0.0}
  friction: 0.5352896898115805
  index: [5, 10]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 28.0, y: 20.0, z: 0.0}
  friction: 0.5415109360891036
  index: [5, 11]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 36.0, y: 20.0, z: 0.0}
  friction: 0.33762119237029686
  index: [5, 12]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 44.0, y: 20.0, z: 0.0}
  friction: 0.4085892278592804
  index: [5, 13]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 52.0, y: 20.0, z: 0.0}
  friction: 0.48771541663285445
  index: [5, 14]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 60.0, y: 20.0, z: 0.0}
  friction: 0.4362253213947421
  index: [5, 15]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -60.0, y: 12.0, z: 0.0}
  friction: 0.48844220885581224
  index: [6, 0]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -52.0, y: 12.0, z: 0.0}
  friction: 0.47586803563519264
  index: [6, 1]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -44.0, y: 12.0, z: 0.0}
  friction: 0.399244343124238
  index: [6, 2]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -36.0, y: 12.0, z: 0.0}
  friction: 0.44392722120155925
  index: [6, 3]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -28.0, y: 12.0, z: 0.0}
  friction: 0.5138135827924235
  index: [6, 4]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -20.0, y: 12.0, z: 0.0}
  friction: 0.3557214476396826
  index: [6, 5]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -12.0, y: 12.0, z: 0.0}
  friction: 0.5340876948056651
  index: [6, 6]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -4.0, y: 12.0, z: 0.0}
  friction: 0.4495753697221779
  index: [6, 7]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 4.0, y: 12.0, z: 0.0}
  friction: 0.5095492144053577
  index: [6, 8]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 12.0, y: 12.0, z: 0.0}
  friction: 0.49386712593829835
  index: [6, 9]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 20.0, y: 12.0, z: 0.0}
  friction: 0.4416936184139189
  index: [6, 10]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 28.0, y: 12.0, z: 0.0}
  friction: 0.48438718747063053
  index: [6, 11]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 36.0, y: 12.0, z: 0.0}
  friction: 0.4858479055254321
  index: [6, 12]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 44.0, y: 12.0, z: 0.0}
  friction: 0.47047948647846066
  index: [6, 13]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 52.0, y: 12.0, z: 0.0}
  friction: 0.38272688731843413
  index: [6, 14]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 60.0, y: 12.0, z: 0.0}
  friction: 0.5152131157877669
  index: [6, 15]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -60.0, y: 4.0, z: 0.0}
  friction: 0.6095598513866843
  index: [7, 0]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -52.0, y: 4.0, z: 0.0}
  friction: 0.4175888441615069
  index: [7, 1]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -44.0, y: 4.0, z: 0.0}
  friction: 0.37821335784568266
  index: [7, 2]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -36.0, y: 4.0, z: 0.0}
  friction: 0.407138675409072
  index: [7, 3]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -28.0, y: 4.0, z: 0.0}
  friction: 0.4745855120743804
  index: [7, 4]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -20.0, y: 4.0, z: 0.0}
  friction: 0.42787688643473587
  index: [7, 5]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -12.0, y: 4.0, z: 0.0}
  friction: 0.4358333012965456
  index: [7, 6]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -4.0, y: 4.0, z: 0.0}
  friction: 0.4893203368969733
  index: [7, 7]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 4.0, y: 4.0, z: 0.0}
  friction: 0.37136884636250367
  index: [7, 8]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 12.0, y: 4.0, z: 0.0}
  friction: 0.3646404701201493
  index: [7, 9]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 20.0, y: 4.0, z: 0.0}
  friction: 0.4021548161067008
  index: [7, 10]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 28.0, y: 4.0, z: 0.0}
  friction: 0.3854034440513489
  index: [7, 11]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 36.0, y: 4.0, z: 0.0}
  friction: 0.46439348641640427
  index: [7, 12]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 44.0, y: 4.0, z: 0.0}
  friction: 0.44589780872392254
  index: [7, 13]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 52.0, y: 4.0, z: 0.0}
  friction: 0.4619273722628738
  index: [7, 14]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 60.0, y: 4.0, z: 0.0}
  friction: 0.425503603778859
  index: [7, 15]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -60.0, y: -4.0, z: 0.0}
  friction: 0.6549319688317239
  index: [8, 0]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -52.0, y: -4.0, z: 0.0}
  friction: 0.46485037542129426
  index: [8, 1]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -44.0, y: -4.0, z: 0.0}
  friction: 0.5586627088699344
  index: [8, 2]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -36.0, y: -4.0, z: 0.0}
  friction: 0.4543472107332267
  index: [8, 3]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -28.0, y: -4.0, z: 0.0}
  friction: 0.4736022354221035
  index: [8, 4]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -20.0, y: -4.0, z: 0.0}
  friction: 0.5253180992780601
  index: [8, 5]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -12.0, y: -4.0, z: 0.0}
  friction: 0.5853533471720784
  index: [8, 6]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -4.0, y: -4.0, z: 0.0}
  friction: 0.4686219242354214
  index: [8, 7]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 4.0, y: -4.0, z: 0.0}
  friction: 0.4027761568275297
  index: [8, 8]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 12.0, y: -4.0, z: 0.0}
  friction: 0.42693272296559126
  index: [8, 9]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 20.0, y: -4.0, z: 0.0}
  friction: 0.34614935777234973
  index: [8, 10]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 28.0, y: -4.0, z: 0.0}
  friction: 0.3954166070151428
  index: [8, 11]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 36.0, y: -4.0, z: 0.0}
  friction: 0.44470566914603193
  index: [8, 12]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 44.0, y: -4.0, z: 0.0}
  friction: 0.38735895421402927
  index: [8, 13]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 52.0, y: -4.0, z: 0.0}
  friction: 0.40896968337272954
  index: [8, 14]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 60.0, y: -4.0, z: 0.0}
  friction: 0.4133735973502328
  index: [8, 15]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -60.0, y: -12.0, z: 0.0}
  friction: 0.5650011030600014
  index: [9, 0]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -52.0, y: -12.0, z: 0.0}
  friction: 0.5866401828505226
  index: [9, 1]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -44.0, y: -12.0, z: 0.0}
  friction: 0.6176851384515653
  index: [9, 2]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -36.0, y: -12.0, z: 0.0}
  friction: 0.4841723746859145
  index: [9, 3]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -28.0, y: -12.0, z: 0.0}
  friction: 0.7937446247791986
  index: [9, 4]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -20.0, y: -12.0, z: 0.0}
  friction: 0.4355398026546981
  index: [9, 5]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -12.0, y: -12.0, z: 0.0}
  friction: 0.5259362158836168
  index: [9, 6]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -4.0, y: -12.0, z: 0.0}
  friction: 0.43613002196809064
  index: [9, 7]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 4.0, y: -12.0, z: 0.0}
  friction: 0.38420280191313516
  index: [9, 8]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 12.0, y: -12.0, z: 0.0}
  friction: 0.5754374350748941
  index: [9, 9]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 20.0, y: -12.0, z: 0.0}
  friction: 0.35350884831126217
  index: [9, 10]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 28.0, y: -12.0, z: 0.0}
  friction: 0.3707931139709726
  index: [9, 11]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 36.0, y: -12.0, z: 0.0}
  friction: 0.5442457085739071
  index: [9, 12]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 44.0, y: -12.0, z: 0.0}
  friction: 0.5254032595042648
  index: [9, 13]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 52.0, y: -12.0, z: 0.0}
  friction: 0.47896065497086265
  index: [9, 14]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 60.0, y: -12.0, z: 0.0}
  friction: 0.501435106676593
  index: [9, 15]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -60.0, y: -20.0, z: 0.0}
  friction: 0.507172328120926
  index: [10, 0]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -52.0, y: -20.0, z: 0.0}
  friction: 0.3861136317222601
  index: [10, 1]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -44.0, y: -20.0, z: 0.0}
  friction: 0.49859931259297163
  index: [10, 2]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -36.0, y: -20.0, z: 0.0}
  friction: 0.4489543705656784
  index: [10, 3]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -28.0, y: -20.0, z: 0.0}
  friction: 0.307549917834136
  index: [10, 4]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -20.0, y: -20.0, z: 0.0}
  friction: 0.6551754145279667
  index: [10, 5]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -12.0, y: -20.0, z: 0.0}
  friction: 0.5791754070047421
  index: [10, 6]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -4.0, y: -20.0, z: 0.0}
  friction: 0.5190319250346898
  index: [10, 7]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 4.0, y: -20.0, z: 0.0}
  friction: 0.42012581863444753
  index: [10, 8]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 12.0, y: -20.0, z: 0.0}
  friction: 0.4986768176213411
  index: [10, 9]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 20.0, y: -20.0, z: 0.0}
  friction: 0.396107849186686
  index: [10, 10]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 28.0, y: -20.0, z: 0.0}
  friction: 0.6195128922538276
  index: [10, 11]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 36.0, y: -20.0, z: 0.0}
  friction: 0.45399242662584566
  index: [10, 12]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 44.0, y: -20.0, z: 0.0}
  friction: 0.5499371356449405
  index: [10, 13]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 52.0, y: -20.0, z: 0.0}
  friction: 0.5244220625099973
  index: [10, 14]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 60.0, y: -20.0, z: 0.0}
  friction: 0.3235823007186052
  index: [10, 15]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -60.0, y: -28.0, z: 0.0}
  friction: 0.5245437144415396
  index: [11, 0]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -52.0, y: -28.0, z: 0.0}
  friction: 0.39450248720700903
  index: [11, 1]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -44.0, y: -28.0, z: 0.0}
  friction: 0.6224883952474928
  index: [11, 2]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -36.0, y: -28.0, z: 0.0}
  friction: 0.4391836699941235
  index: [11, 3]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -28.0, y: -28.0, z: 0.0}
  friction: 0.6853059713819306
  index: [11, 4]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -20.0, y: -28.0, z: 0.0}
  friction: 0.6739036411773169
  index: [11, 5]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -12.0, y: -28.0, z: 0.0}
  friction: 0.6116683121443433
  index: [11, 6]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -4.0, y: -28.0, z: 0.0}
  friction: 0.5106976599164894
  index: [11, 7]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: 4.0, y: -28.0, z: 0.0}
  friction: 0.4892032856783246
  index: [11, 8]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: 12.0, y: -28.0, z: 0.0}
  friction: 0.4866088396402286
  index: [11, 9]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 20.0, y: -28.0, z: 0.0}
  friction: 0.3146781392401611
  index: [11, 10]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 28.0, y: -28.0, z: 0.0}
  friction: 0.5172595430300293
  index: [11, 11]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 36.0, y: -28.0, z: 0.0}
  friction: 0.5121718110347037
  index: [11, 12]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 44.0, y: -28.0, z: 0.0}
  friction: 0.44552810390206704
  index: [11, 13]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 52.0, y: -28.0, z: 0.0}
  friction: 0.4680039532964436
  index: [11, 14]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 60.0, y: -28.0, z: 0.0}
  friction: 0.3947231149444803
  index: [11, 15]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -60.0, y: -36.0, z: 0.0}
  friction: 0.5027848518512334
  index: [12, 0]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -52.0, y: -36.0, z: 0.0}
  friction: 0.5212720514998179
  index: [12, 1]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -44.0, y: -36.0, z: 0.0}
  friction: 0.45639152286330653
  index: [12, 2]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -36.0, y: -36.0, z: 0.0}
  friction: 0.3862468812781291
  index: [12, 3]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -28.0, y: -36.0, z: 0.0}
  friction: 0.5810213124702235
  index: [12, 4]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -20.0, y: -36.0, z: 0.0}
  friction: 0.4226926133334057
  index: [12, 5]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -12.0, y: -36.0, z: 0.0}
  friction: 0.5872098178597762
  index: [12, 6]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -4.0, y: -36.0, z: 0.0}
  friction: 0.44568879948507684
  index: [12, 7]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: 4.0, y: -36.0, z: 0.0}
  friction: 0.6003759753958837
  index: [12, 8]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: 12.0, y: -36.0, z: 0.0}
  friction: 0.5514762279972324
  index: [12, 9]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: 20.0, y: -36.0, z: 0.0}
  friction: 0.5267808879630902
  index: [12, 10]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: 28.0, y: -36.0, z: 0.0}
  friction: 0.4846202453388121
  index: [12, 11]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 36.0, y: -36.0, z: 0.0}
  friction: 0.5791399562648637
  index: [12, 12]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 44.0, y: -36.0, z: 0.0}
  friction: 0.545868828283216
  index: [12, 13]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 52.0, y: -36.0, z: 0.0}
  friction: 0.5363640517906463
  index: [12, 14]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 60.0, y: -36.0, z: 0.0}
  friction: 0.5396516349840559
  index: [12, 15]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -60.0, y: -44.0, z: 0.0}
  friction: 0.665769269552923
  index: [13, 0]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -52.0, y: -44.0, z: 0.0}
  friction: 0.5321901231238487
  index: [13, 1]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -44.0, y: -44.0, z: 0.0}
  friction: 0.47411323084756246
  index: [13, 2]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -36.0, y: -44.0, z: 0.0}
  friction: 0.6049519257415059
  index: [13, 3]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -28.0, y: -44.0, z: 0.0}
  friction: 0.5331285446154551
  index: [13, 4]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -20.0, y: -44.0, z: 0.0}
  friction: 0.7007540455571017
  index: [13, 5]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -12.0, y: -44.0, z: 0.0}
  friction: 0.5407845930916515
  index: [13, 6]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -4.0, y: -44.0, z: 0.0}
  friction: 0.4855289205204749
  index: [13, 7]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: 4.0, y: -44.0, z: 0.0}
  friction: 0.6308597713866196
  index: [13, 8]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: 12.0, y: -44.0, z: 0.0}
  friction: 0.5801963590642369
  index: [13, 9]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: 20.0, y: -44.0, z: 0.0}
  friction: 0.47658750835939356
  index: [13, 10]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: 28.0, y: -44.0, z: 0.0}
  friction: 0.4079359367049127
  index: [13, 11]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: 36.0, y: -44.0, z: 0.0}
  friction: 0.6716038584764314
  index: [13, 12]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: 44.0, y: -44.0, z: 0.0}
  friction: 0.5087798906709153
  index: [13, 13]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 52.0, y: -44.0, z: 0.0}
  friction: 0.614809468808942
  index: [13, 14]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: 60.0, y: -44.0, z: 0.0}
  friction: 0.4477553120272528
  index: [13, 15]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -60.0, y: -52.0, z: 0.0}
  friction: 0.6012889791958198
  index: [14, 0]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -52.0, y: -52.0, z: 0.0}
  friction: 0.6201388612895419
  index: [14, 1]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -44.0, y: -52.0, z: 0.0}
  friction: 0.4331946874677072
  index: [14, 2]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -36.0, y: -52.0, z: 0.0}
  friction: 0.6637545435416029
  index: [14, 3]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -28.0, y: -52.0, z: 0.0}
  friction: 0.5221093044119102
  index: [14, 4]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -20.0, y: -52.0, z: 0.0}
  friction: 0.5374171825301312
  index: [14, 5]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -12.0, y: -52.0, z: 0.0}
  friction: 0.6659944515832924
  index: [14, 6]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -4.0, y: -52.0, z: 0.0}
  friction: 0.6882381158155212
  index: [14, 7]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: 4.0, y: -52.0, z: 0.0}
  friction: 0.5036590932071647
  index: [14, 8]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: 12.0, y: -52.0, z: 0.0}
  friction: 0.5334432956901531
  index: [14, 9]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: 20.0, y: -52.0, z: 0.0}
  friction: 0.5680474650753136
  index: [14, 10]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: 28.0, y: -52.0, z: 0.0}
  friction: 0.47470484697375365
  index: [14, 11]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: 36.0, y: -52.0, z: 0.0}
  friction: 0.39191433460127933
  index: [14, 12]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: 44.0, y: -52.0, z: 0.0}
  friction: 0.5011474457135046
  index: [14, 13]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: 52.0, y: -52.0, z: 0.0}
  friction: 0.49849841355244834
  index: [14, 14]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: 60.0, y: -52.0, z: 0.0}
  friction: 0.46324875092851103
  index: [14, 15]
  is_deformable: false
  restitution: 0.01
  terrain_type: wood
  texture_file: terrain/textures/rigid/wood/wood2.jpg
- center_position: {x: -60.0, y: -60.0, z: 0.0}
  friction: 0.3883864180850258
  index: [15, 0]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -52.0, y: -60.0, z: 0.0}
  friction: 0.5564116822442304
  index: [15, 1]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -44.0, y: -60.0, z: 0.0}
  friction: 0.48716595537237767
  index: [15, 2]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -36.0, y: -60.0, z: 0.0}
  friction: 0.6285904446026185
  index: [15, 3]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -28.0, y: -60.0, z: 0.0}
  friction: 0.42160100044897164
  index: [15, 4]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -20.0, y: -60.0, z: 0.0}
  friction: 0.5146637732030213
  index: [15, 5]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -12.0, y: -60.0, z: 0.0}
  friction: 0.6234184489804128
  index: [15, 6]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: -4.0, y: -60.0, z: 0.0}
  friction: 0.4924525623296073
  index: [15, 7]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: 4.0, y: -60.0, z: 0.0}
  friction: 0.6288085725128766
  index: [15, 8]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: 12.0, y: -60.0, z: 0.0}
  friction: 0.5809946234931217
  index: [15, 9]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: 20.0, y: -60.0, z: 0.0}
  friction: 0.4709019904488473
  index: [15, 10]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: 28.0, y: -60.0, z: 0.0}
  friction: 0.5782440562169908
  index: [15, 11]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: 36.0, y: -60.0, z: 0.0}
  friction: 0.5356321329400595
  index: [15, 12]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: 44.0, y: -60.0, z: 0.0}
  friction: 0.4424285642848708
  index: [15, 13]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: 52.0, y: -60.0, z: 0.0}
  friction: 0.6524476352973688
  index: [15, 14]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
- center_position: {x: 60.0, y: -60.0, z: 0.0}
  friction: 0.47613916629218445
  index: [15, 15]
  is_deformable: false
  restitution: 0.01
  terrain_type: gravel
  texture_file: terrain/textures/rigid/gravel/gravel3.jpg
