-- flapdyn.batch (placeholder): installs its functions into the flapdyn table.
return function(flapdyn)
end
